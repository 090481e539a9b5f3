#include "render/gl_util.h"

#include <fmt/format.h>

#include <stdexcept>

namespace sph::gl {

namespace {

std::string shaderLog(GLuint s) {
  GLint n = 0;
  glGetShaderiv(s, GL_INFO_LOG_LENGTH, &n);
  std::string log(std::size_t(std::max(n, 1)), '\0');
  glGetShaderInfoLog(s, n, nullptr, log.data());
  return log.c_str();
}

std::string programLog(GLuint p) {
  GLint n = 0;
  glGetProgramiv(p, GL_INFO_LOG_LENGTH, &n);
  std::string log(std::size_t(std::max(n, 1)), '\0');
  glGetProgramInfoLog(p, n, nullptr, log.data());
  return log.c_str();
}

}  // namespace

GLuint buildProgram(const std::vector<ShaderSource>& stages) {
  const GLuint prog = glCreateProgram();
  std::vector<GLuint> shaders;
  std::string names;
  for (const auto& st : stages) {
    const GLuint s = glCreateShader(st.stage);
    glShaderSource(s, 1, &st.text, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      const std::string log = shaderLog(s);
      glDeleteShader(s);
      for (GLuint o : shaders) glDeleteShader(o);
      glDeleteProgram(prog);
      throw std::runtime_error(fmt::format("shaders/{}: compile error:\n{}", st.name, log));
    }
    glAttachShader(prog, s);
    shaders.push_back(s);
    names += (names.empty() ? "" : ", ") + std::string(st.name);
  }
  glLinkProgram(prog);
  for (GLuint s : shaders) glDeleteShader(s);
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (!ok) {
    const std::string log = programLog(prog);
    glDeleteProgram(prog);
    throw std::runtime_error(fmt::format("shaders {}: link error:\n{}", names, log));
  }
  return prog;
}

void check(const char* what) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) throw std::runtime_error(fmt::format("OpenGL error 0x{:04x} in {}", e, what));
}

GLint uniform(GLuint program, const char* name) { return glGetUniformLocation(program, name); }

}  // namespace sph::gl
