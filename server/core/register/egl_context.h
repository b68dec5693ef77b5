// Register (thesis 4.5.3, the Inserter's drawing surface): a headless EGL + OpenGL ES 3 context
// with no window and no default framebuffer; callers render into their own framebuffer objects.
// Used by the AR compositor and by the synthetic scene renderer (tools/synth); it knows nothing
// about what is drawn.
//
// Display choice, first that yields a GLES 3 context wins (a later platform is not even queried):
//   1. EGL_PLATFORM_SURFACELESS_MESA via eglGetPlatformDisplayEXT (Mesa: llvmpipe, radeonsi, iris),
//   2. EGL_PLATFORM_DEVICE_EXT, each device of eglQueryDevicesEXT in turn (NVIDIA headless),
//   3. eglGetDisplay(EGL_DEFAULT_DISPLAY).
// MARRT_EGL_PLATFORM=surfaceless|device|default restricts the choice to one of them (e.g.
// `device` on a machine where Mesa's surfaceless platform would pick llvmpipe over the GPU).
// The context is created without a config (EGL_KHR_no_config_context) where the display allows
// it and made current with no surface (EGL_KHR_surfaceless_context); otherwise a 1x1 pbuffer
// stands in.
//
// Threading: an EGL context is current on at most one thread at a time, and a thread has at most
// one current context. Use one EglContext per thread; to hand one to another thread, Release() it
// on the old thread and MakeCurrent() it on the new one. Create() returns with the context current
// on the calling thread. Destroy it on the thread it is current on (or after Release()).
// Release() and the destructor also free the calling thread's EGL state (eglReleaseThread) when
// no context is left current on it, so a thread that only borrowed EGL (a gRPC thread opening or
// closing a session) may end at any time, even while the process exits.
// Displays are shared process-wide and reference-counted, so contexts can come and go freely.
#pragma once

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

class EglContext {
 public:
  // Fails with FailedPrecondition naming the EGL call that failed and its EGL error code (one
  // line per display tried) when no display yields an OpenGL ES 3 context.
  static absl::StatusOr<std::unique_ptr<EglContext>> Create();

  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  // Binds the context to the calling thread (no-op if it already is).
  absl::Status MakeCurrent();
  // Unbinds the context from the calling thread.
  absl::Status Release();

  // GL_RENDERER, GL_VERSION and the EGL platform used ("surfaceless", "device", "default"),
  // read once at creation; callable from any thread.
  std::string Renderer() const { return renderer_; }
  std::string Version() const { return version_; }
  std::string Platform() const { return platform_; }
  // Whether GL_EXTENSIONS lists `name` (read once at creation).
  bool HasGlExtension(const std::string& name) const;

 private:
  EglContext() = default;
  // A GLES 3 context on an EGLDisplay (initialised and referenced here); the error says which
  // EGL call failed.
  static absl::StatusOr<std::unique_ptr<EglContext>> OnDisplay(void* egl_display, const std::string& platform);

  // EGLDisplay, EGLContext, EGLSurface: opaque here so that EGL headers stay out of includers.
  void* display_ = nullptr;
  void* context_ = nullptr;
  void* surface_ = nullptr;  // EGL_NO_SURFACE unless the display lacks surfaceless contexts.
  std::string renderer_;
  std::string version_;
  std::string platform_;
  std::string gl_extensions_;
};

}  // namespace marrt
