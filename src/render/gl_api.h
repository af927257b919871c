// Internal: the one place OpenGL is included. OSMesa exports the GL 3.3 core entry points
// directly, so prototypes are enough (TOOLCHAIN.md); never link libGL beside OSMesa.
// Only src/render/*.cpp may include this header.
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/osmesa.h>
#include <GL/glext.h>
