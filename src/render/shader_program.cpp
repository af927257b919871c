#include "render/shader_program.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "render/renderer.h"

namespace terracut {

std::string defaultShaderDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("TERRACUT_SHADER_DIR"); env && *env) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  const fs::path dir = exe.parent_path();
  for (const fs::path& c : {dir / ".." / "share" / "terracut" / "shaders", dir / "shaders"})
    if (fs::is_regular_file(c / "mesh.vert", ec)) return c.lexically_normal().string();
  return "";
}

}  // namespace terracut

namespace terracut::detail {

std::string readShaderFile(const std::string& dir, const std::string& name) {
  const std::string path = (std::filesystem::path(dir) / name).string();
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw Error("cannot read shader '" + path +
                "' (shaders are loaded at run time from RendererOptions::shader_dir or, when "
                "that is empty, from $TERRACUT_SHADER_DIR, <exe dir>/../share/terracut/shaders "
                "or <exe dir>/shaders)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

namespace {

GLuint compile(GLenum type, const std::string& source, const std::string& path) {
  GLuint sh = glCreateShader(type);
  const char* src = source.c_str();
  glShaderSource(sh, 1, &src, nullptr);
  glCompileShader(sh);
  GLint ok = 0;
  glGetShaderiv(sh, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetShaderiv(sh, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(len > 1 ? len : 1), '\0');
    glGetShaderInfoLog(sh, len, nullptr, log.data());
    glDeleteShader(sh);
    throw Error("shader '" + path + "' does not compile:\n" + log);
  }
  return sh;
}

}  // namespace

GLuint buildProgram(const std::string& dir, const std::string& vert, const std::string& frag) {
  const std::string vpath = (std::filesystem::path(dir) / vert).string();
  const std::string fpath = (std::filesystem::path(dir) / frag).string();
  GLuint vs = compile(GL_VERTEX_SHADER, readShaderFile(dir, vert), vpath);
  GLuint fs = 0;
  try {
    fs = compile(GL_FRAGMENT_SHADER, readShaderFile(dir, frag), fpath);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  GLuint prog = glCreateProgram();
  glAttachShader(prog, vs);
  glAttachShader(prog, fs);
  glLinkProgram(prog);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetProgramiv(prog, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(len > 1 ? len : 1), '\0');
    glGetProgramInfoLog(prog, len, nullptr, log.data());
    glDeleteProgram(prog);
    throw Error("shaders '" + vpath + "' + '" + fpath + "' do not link:\n" + log);
  }
  return prog;
}

GLint uniform(GLuint program, const char* name) {
  const GLint loc = glGetUniformLocation(program, name);
  if (loc < 0) throw Error(std::string("shader uniform '") + name + "' not found");
  return loc;
}

}  // namespace terracut::detail
