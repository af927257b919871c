// Internal: the one place OpenGL is included. OSMesa exports the GL 3.3 core entry points
// directly (libOSMesa.so defines glGenVertexArrays etc.), so prototypes are enough; never
// link libGL beside OSMesa (two GL dispatch tables in one process).
// Only src/render/*.cpp may include this header.
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/osmesa.h>
#include <GL/glext.h>
