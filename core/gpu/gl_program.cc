#include "core/gpu/gl_program.h"

#include <epoxy/gl.h>

namespace glint::gpu {

unsigned LinkProgram(const std::vector<std::pair<unsigned, std::string>>& stages, const std::string& what,
                     std::string* why) {
  std::vector<GLuint> shaders;
  auto release = [&] {
    for (GLuint sh : shaders) glDeleteShader(sh);
  };
  for (const auto& [stage, source] : stages) {
    const GLuint sh = glCreateShader(stage);
    shaders.push_back(sh);
    const char* src = source.c_str();
    glShaderSource(sh, 1, &src, nullptr);
    glCompileShader(sh);
    GLint ok = 0;
    glGetShaderiv(sh, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      char log[4096];
      glGetShaderInfoLog(sh, sizeof log, nullptr, log);
      *why = what + " shader does not compile: " + log;
      release();
      return 0;
    }
  }
  const GLuint prog = glCreateProgram();
  for (GLuint sh : shaders) glAttachShader(prog, sh);
  glLinkProgram(prog);
  release();
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(prog, sizeof log, nullptr, log);
    *why = what + " program does not link: " + log;
    glDeleteProgram(prog);
    return 0;
  }
  return prog;
}

}  // namespace glint::gpu
