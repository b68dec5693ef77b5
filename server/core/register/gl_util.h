// Register, the Inserter's drawing surface (thesis 4.5.3): the few OpenGL ES 3 chores every
// renderer here repeats (shader programs, error checks, render targets), written once. Used by
// the Inserter and by the synthetic scene renderer (tools/synth). All need a current context
// (egl_context.h) on the calling thread.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

// Internal error "OpenGL error 0x0502 in <what>" if glGetError reports one (all are drained).
absl::Status GlCheck(const char* what);

// A linked program from vertex + fragment source; the error carries the compiler's log.
absl::StatusOr<unsigned> LinkGlProgram(const char* vertex_source, const char* fragment_source, const char* name);

// FailedPrecondition naming the framebuffer unless the bound GL_FRAMEBUFFER is complete.
absl::Status GlFramebufferComplete(const char* name);

// A one-level 2D texture with nearest filtering and edge clamping (bound on return); and a
// renderbuffer. `internal_format` is a GLenum (GL_RGBA8, GL_R32F, ...).
unsigned GlSingleLevelTexture(unsigned internal_format, int width, int height);
unsigned GlRenderbuffer(unsigned internal_format, int width, int height);

}  // namespace marrt
