// Small OpenGL helpers: shader programs built from the embedded GLSL, error checks.
// GL entry points come from libOpenGL (glvnd) through the glcorearb.h prototypes.
#pragma once

#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <string>
#include <vector>

namespace sph::gl {

struct ShaderSource {
  GLenum stage;
  const char* name;  // file name under shaders/, for messages
  const char* text;
};

// Compiles and links; throws std::runtime_error with the driver's log naming the file.
GLuint buildProgram(const std::vector<ShaderSource>& stages);
// Throws when glGetError reports anything, naming `what`.
void check(const char* what);
GLint uniform(GLuint program, const char* name);  // -1 is allowed (optimised out)

}  // namespace sph::gl
