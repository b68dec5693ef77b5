#include "server/core/register/gl_util.h"

#include <GLES3/gl3.h>

#include <cstdio>

#include "absl/strings/str_cat.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

std::string Hex(unsigned v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%04X", v);
  return buf;
}

absl::StatusOr<GLuint> CompileShader(GLenum type, const char* source, const char* name) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {0};
    glGetShaderInfoLog(shader, sizeof(log), nullptr, log);
    glDeleteShader(shader);
    return absl::InternalError(absl::StrCat("compiling ", name, ": ", log));
  }
  return shader;
}

}  // namespace

absl::Status GlCheck(const char* what) {
  const GLenum e = glGetError();
  if (e == GL_NO_ERROR) return absl::OkStatus();
  while (glGetError() != GL_NO_ERROR) {
  }
  return absl::InternalError(absl::StrCat("OpenGL error ", Hex(e), " in ", what));
}

absl::StatusOr<unsigned> LinkGlProgram(const char* vs_source, const char* fs_source, const char* name) {
  MARRT_ASSIGN_OR_RETURN(const GLuint vs, CompileShader(GL_VERTEX_SHADER, vs_source, name));
  auto fs = CompileShader(GL_FRAGMENT_SHADER, fs_source, name);
  if (!fs.ok()) {
    glDeleteShader(vs);
    return fs.status();
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, *fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(*fs);
  GLint ok = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {0};
    glGetProgramInfoLog(program, sizeof(log), nullptr, log);
    glDeleteProgram(program);
    return absl::InternalError(absl::StrCat("linking ", name, ": ", log));
  }
  return program;
}

absl::Status GlFramebufferComplete(const char* name) {
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status == GL_FRAMEBUFFER_COMPLETE) return absl::OkStatus();
  return absl::FailedPreconditionError(absl::StrCat(name, " framebuffer incomplete: ", Hex(status)));
}

unsigned GlSingleLevelTexture(unsigned internal_format, int width, int height) {
  GLuint tex = 0;
  glGenTextures(1, &tex);
  glBindTexture(GL_TEXTURE_2D, tex);
  glTexStorage2D(GL_TEXTURE_2D, 1, internal_format, width, height);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return tex;
}

unsigned GlRenderbuffer(unsigned internal_format, int width, int height) {
  GLuint rb = 0;
  glGenRenderbuffers(1, &rb);
  glBindRenderbuffer(GL_RENDERBUFFER, rb);
  glRenderbufferStorage(GL_RENDERBUFFER, internal_format, width, height);
  return rb;
}

}  // namespace marrt
