#include "server/core/register/egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"

namespace marrt {
namespace {

std::string EglErrorName(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return "unknown EGL error";
  }
}

// "EGL_BAD_MATCH (0x3009)".
std::string EglErrorText(EGLint code) {
  char hex[16];
  std::snprintf(hex, sizeof(hex), "0x%04X", static_cast<unsigned>(code));
  return absl::StrCat(EglErrorName(code), " (", hex, ")");
}

// "<call> failed: EGL_BAD_MATCH (0x3009)", for the error the last EGL call left.
std::string EglFailure(const char* call) { return absl::StrCat(call, " failed: ", EglErrorText(eglGetError())); }

bool HasToken(const char* list, const char* token) {
  if (list == nullptr) return false;
  for (absl::string_view t : absl::StrSplit(list, ' ', absl::SkipEmpty())) {
    if (t == token) return true;
  }
  return false;
}

// A thread that has made any EGL call holds per-thread state of libEGL (libglvnd) and of the
// vendor library, freed by thread-specific-data destructors when the thread ends. A thread that
// ends while the process exits (gRPC's executor threads are joined then) would run those
// destructors after libEGL's own teardown had freed that state: a SIGSEGV at exit, seen about
// once in 45 runs of a service test. eglReleaseThread frees the state now, so a thread that no
// longer has a context current holds nothing EGL's teardown can race with.
void ForgetThreadIfIdle() {
  if (eglGetCurrentContext() == EGL_NO_CONTEXT) eglReleaseThread();
}

// eglTerminate ends every context of a display at once, so displays are initialised once per
// process user and terminated when the last EglContext on them is gone.
class DisplayRegistry {
 public:
  static DisplayRegistry& Get() {
    static DisplayRegistry* registry = new DisplayRegistry();  // never destroyed: outlives statics
    return *registry;
  }
  // eglInitialize (idempotent in EGL) plus one reference. Returns an error text or "".
  std::string Acquire(EGLDisplay display) {
    absl::MutexLock lock(&mu_);
    EGLint major = 0, minor = 0;
    if (eglInitialize(display, &major, &minor) != EGL_TRUE) return EglFailure("eglInitialize");
    ++refs_[display];
    return "";
  }
  void Unref(EGLDisplay display) {
    absl::MutexLock lock(&mu_);
    auto it = refs_.find(display);
    if (it == refs_.end()) return;
    if (--it->second == 0) {
      refs_.erase(it);
      eglTerminate(display);
    }
  }

 private:
  absl::Mutex mu_;
  std::map<EGLDisplay, int> refs_ ABSL_GUARDED_BY(mu_);
};

struct Candidate {
  std::string platform;  // what the error text and Platform() call it
  EGLDisplay display = EGL_NO_DISPLAY;
  std::string error;  // why no display could be had, if display == EGL_NO_DISPLAY
};

// The client extensions and eglGetPlatformDisplayEXT, when offered.
struct ClientApi {
  const char* extensions = nullptr;  // NULL without EGL_EXT_client_extensions
  PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display = nullptr;
};

ClientApi QueryClientApi() {
  ClientApi api;
  api.extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (HasToken(api.extensions, "EGL_EXT_platform_base")) {
    api.get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  }
  return api;
}

std::vector<Candidate> SurfacelessDisplays(const ClientApi& api) {
  if (api.get_platform_display == nullptr || !HasToken(api.extensions, "EGL_MESA_platform_surfaceless")) {
    return {{"surfaceless", EGL_NO_DISPLAY, "EGL_EXT_platform_base / EGL_MESA_platform_surfaceless not offered"}};
  }
  Candidate c{"surfaceless", EGL_NO_DISPLAY, ""};
  c.display = api.get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (c.display == EGL_NO_DISPLAY) c.error = EglFailure("eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA)");
  return {c};
}

std::vector<Candidate> DeviceDisplays(const ClientApi& api) {
  const bool enumerable =
      HasToken(api.extensions, "EGL_EXT_device_enumeration") || HasToken(api.extensions, "EGL_EXT_device_base");
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(enumerable ? eglGetProcAddress("eglQueryDevicesEXT") : nullptr);
  if (api.get_platform_display == nullptr || query_devices == nullptr ||
      !HasToken(api.extensions, "EGL_EXT_platform_device")) {
    return {{"device", EGL_NO_DISPLAY, "EGL_EXT_platform_device / EGL_EXT_device_enumeration not offered"}};
  }
  constexpr EGLint kMaxDevices = 16;
  EGLDeviceEXT devices[kMaxDevices];
  EGLint num_devices = 0;
  if (query_devices(kMaxDevices, devices, &num_devices) != EGL_TRUE) {
    return {{"device", EGL_NO_DISPLAY, EglFailure("eglQueryDevicesEXT")}};
  }
  if (num_devices == 0) return {{"device", EGL_NO_DISPLAY, "eglQueryDevicesEXT found no devices"}};
  std::vector<Candidate> out;
  for (EGLint i = 0; i < num_devices; ++i) {
    Candidate c{absl::StrCat("device ", i), EGL_NO_DISPLAY, ""};
    c.display = api.get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
    if (c.display == EGL_NO_DISPLAY) c.error = EglFailure("eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT)");
    out.push_back(c);
  }
  return out;
}

std::vector<Candidate> DefaultDisplays(const ClientApi&) {
  Candidate c{"default", EGL_NO_DISPLAY, ""};
  c.display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (c.display == EGL_NO_DISPLAY) c.error = EglFailure("eglGetDisplay(EGL_DEFAULT_DISPLAY)");
  return {c};
}

// In order of preference; a later platform is only queried if the earlier ones failed.
constexpr struct {
  const char* name;
  std::vector<Candidate> (*displays)(const ClientApi&);
} kPlatforms[] = {{"surfaceless", SurfacelessDisplays}, {"device", DeviceDisplays}, {"default", DefaultDisplays}};

const char* GlString(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s != nullptr ? reinterpret_cast<const char*>(s) : "";
}

}  // namespace

absl::StatusOr<std::unique_ptr<EglContext>> EglContext::Create() {
  const char* forced = std::getenv("MARRT_EGL_PLATFORM");
  const std::string only = forced != nullptr ? forced : "";
  if (!only.empty() && only != "surfaceless" && only != "device" && only != "default") {
    return absl::InvalidArgumentError(
        absl::StrCat("MARRT_EGL_PLATFORM='", only, "' is unknown; valid: surfaceless, device, default"));
  }
  const ClientApi api = QueryClientApi();
  std::vector<std::string> failures;
  for (const auto& platform : kPlatforms) {
    if (!only.empty() && only != platform.name) continue;
    for (const Candidate& candidate : platform.displays(api)) {
      if (candidate.display == EGL_NO_DISPLAY) {
        failures.push_back(absl::StrCat(candidate.platform, ": ", candidate.error));
        continue;
      }
      auto context = OnDisplay(candidate.display, platform.name);
      if (context.ok()) return context;
      failures.push_back(absl::StrCat(candidate.platform, ": ", context.status().message()));
    }
  }
  return absl::FailedPreconditionError(
      absl::StrCat("cannot start a headless EGL + OpenGL ES 3 context; tried ", absl::StrJoin(failures, "; ")));
}

absl::StatusOr<std::unique_ptr<EglContext>> EglContext::OnDisplay(void* egl_display, const std::string& platform) {
  const EGLDisplay display = egl_display;
  if (std::string err = DisplayRegistry::Get().Acquire(display); !err.empty()) return absl::UnavailableError(err);
  // From here on `context` owns the display reference; its destructor cleans up on failure.
  std::unique_ptr<EglContext> context(new EglContext());
  context->display_ = display;
  context->platform_ = platform;

  if (eglBindAPI(EGL_OPENGL_ES_API) != EGL_TRUE)
    return absl::UnavailableError(EglFailure("eglBindAPI(EGL_OPENGL_ES_API)"));
  const char* display_ext = eglQueryString(display, EGL_EXTENSIONS);
  const bool no_config =
      HasToken(display_ext, "EGL_KHR_no_config_context") || HasToken(display_ext, "EGL_MESA_configless_context");
  const bool surfaceless = HasToken(display_ext, "EGL_KHR_surfaceless_context");

  EGLConfig config = EGL_NO_CONFIG_KHR;
  if (!no_config || !surfaceless) {  // a pbuffer stands in for the missing surface, and needs a config
    const EGLint config_attribs[] = {EGL_SURFACE_TYPE,
                                     EGL_PBUFFER_BIT,
                                     EGL_RENDERABLE_TYPE,
                                     EGL_OPENGL_ES3_BIT,
                                     EGL_RED_SIZE,
                                     8,
                                     EGL_GREEN_SIZE,
                                     8,
                                     EGL_BLUE_SIZE,
                                     8,
                                     EGL_NONE};
    EGLint num_configs = 0;
    if (eglChooseConfig(display, config_attribs, &config, 1, &num_configs) != EGL_TRUE) {
      return absl::UnavailableError(EglFailure("eglChooseConfig(pbuffer, GLES3)"));
    }
    if (num_configs == 0) return absl::UnavailableError("eglChooseConfig(pbuffer, GLES3) found no matching config");
  }
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
  const EGLContext egl_context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attribs);
  if (egl_context == EGL_NO_CONTEXT) return absl::UnavailableError(EglFailure("eglCreateContext(OpenGL ES 3.0)"));
  context->context_ = egl_context;
  if (!surfaceless) {
    const EGLint pbuffer_attribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    const EGLSurface surface = eglCreatePbufferSurface(display, config, pbuffer_attribs);
    if (surface == EGL_NO_SURFACE) return absl::UnavailableError(EglFailure("eglCreatePbufferSurface(1x1)"));
    context->surface_ = surface;
  }
  if (absl::Status st = context->MakeCurrent(); !st.ok()) return st;

  GLint gl_major = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &gl_major);
  context->renderer_ = GlString(GL_RENDERER);
  context->version_ = GlString(GL_VERSION);
  if (gl_major < 3) {
    return absl::UnavailableError(
        absl::StrCat("context reports GL_VERSION '", context->version_, "', need OpenGL ES 3"));
  }
  GLint num_ext = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &num_ext);
  for (GLint i = 0; i < num_ext; ++i) {
    const GLubyte* e = glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i));
    if (e != nullptr) absl::StrAppend(&context->gl_extensions_, " ", reinterpret_cast<const char*>(e));
  }
  absl::StrAppend(&context->gl_extensions_, " ");
  return context;
}

EglContext::~EglContext() {
  if (display_ == nullptr) return;
  if (context_ != nullptr) {
    if (eglGetCurrentContext() == context_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
  }
  if (surface_ != nullptr) eglDestroySurface(display_, surface_);
  DisplayRegistry::Get().Unref(display_);
  ForgetThreadIfIdle();
}

absl::Status EglContext::MakeCurrent() {
  if (eglGetCurrentContext() == context_) return absl::OkStatus();
  const EGLSurface surface = surface_ != nullptr ? surface_ : EGL_NO_SURFACE;
  if (eglMakeCurrent(display_, surface, surface, context_) != EGL_TRUE) {
    const EGLint code = eglGetError();
    return absl::FailedPreconditionError(
        absl::StrCat("eglMakeCurrent failed: ", EglErrorText(code),
                     code == EGL_BAD_ACCESS ? " (the context is current on another thread)" : ""));
  }
  return absl::OkStatus();
}

absl::Status EglContext::Release() {
  if (eglGetCurrentContext() != context_) return absl::OkStatus();
  if (eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT) != EGL_TRUE) {
    return absl::InternalError(EglFailure("eglMakeCurrent(EGL_NO_CONTEXT)"));
  }
  ForgetThreadIfIdle();
  return absl::OkStatus();
}

bool EglContext::HasGlExtension(const std::string& name) const {
  return gl_extensions_.find(absl::StrCat(" ", name, " ")) != std::string::npos;
}

}  // namespace marrt
