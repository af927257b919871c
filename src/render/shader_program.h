// Internal: GLSL programs built from files in the shader directory.
#pragma once

#include <string>

#include "render/gl_api.h"

namespace terracut::detail {

/// Contents of dir/name; throws Error naming the full path when it cannot be read.
std::string readShaderFile(const std::string& dir, const std::string& name);

/// Compile and link dir/vert + dir/frag. Throws Error with the file name and the GLSL log.
GLuint buildProgram(const std::string& dir, const std::string& vert, const std::string& frag);

/// glGetUniformLocation that throws when the uniform does not exist (or was optimised
/// away), so a renamed uniform cannot fail silently.
GLint uniform(GLuint program, const char* name);

}  // namespace terracut::detail
