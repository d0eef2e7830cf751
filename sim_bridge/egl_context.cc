#include "sim_bridge/egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <vector>

namespace tevir::sim {
namespace {

// The one place where EGL errors become exceptions.
[[noreturn]] void ThrowEgl(const char* call) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "%s failed: EGL error 0x%04x", call, eglGetError());
  throw EglError(buf);
}

#define TEVIR_EGL_CHECK(cond, call) \
  do {                              \
    if (!(cond)) ThrowEgl(call);    \
  } while (false)

bool HasExtension(const char* extensions, const char* name) {
  if (extensions == nullptr) return false;
  const size_t n = std::strlen(name);
  for (const char* p = extensions; (p = std::strstr(p, name)) != nullptr; p += n) {
    if ((p == extensions || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

// A display on the first EGL device that initialises, or EGL_NO_DISPLAY.
EGLDisplay DeviceDisplay() {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasExtension(client, "EGL_EXT_platform_device")) return EGL_NO_DISPLAY;
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (query_devices == nullptr || get_display == nullptr) return EGL_NO_DISPLAY;
  EGLint count = 0;
  if (!query_devices(0, nullptr, &count) || count <= 0) return EGL_NO_DISPLAY;
  std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
  query_devices(count, devices.data(), &count);
  for (EGLint i = 0; i < count; ++i) {
    EGLDisplay d = get_display(EGL_PLATFORM_DEVICE_EXT, devices[static_cast<size_t>(i)], nullptr);
    EGLint major = 0;
    EGLint minor = 0;
    if (d != EGL_NO_DISPLAY && eglInitialize(d, &major, &minor)) return d;
  }
  return EGL_NO_DISPLAY;
}

EGLDisplay SurfacelessDisplay() {
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_display == nullptr) return EGL_NO_DISPLAY;
  EGLDisplay d = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  EGLint major = 0;
  EGLint minor = 0;
  if (d != EGL_NO_DISPLAY && eglInitialize(d, &major, &minor)) return d;
  return EGL_NO_DISPLAY;
}

// EGL displays are per-process objects (the same handle for every eglGetPlatformDisplay of a
// platform), and eglTerminate ends them for every context: one display is shared by all
// EglContexts and terminated when the last one goes.
struct SharedDisplay {
  std::mutex mutex;
  EGLDisplay display = EGL_NO_DISPLAY;
  std::string platform;
  int users = 0;
};

SharedDisplay& Shared() {
  static SharedDisplay shared;
  return shared;
}

EGLDisplay AcquireDisplay(std::string* platform) {
  SharedDisplay& s = Shared();
  std::lock_guard<std::mutex> lock(s.mutex);
  if (s.users == 0) {
    const char* forced = std::getenv("TEVIR_EGL_PLATFORM");
    const std::string want = forced == nullptr ? "" : forced;
    EGLDisplay display = EGL_NO_DISPLAY;
    if (want.empty() || want == "device") {
      display = DeviceDisplay();
      s.platform = "device";
    }
    if (display == EGL_NO_DISPLAY && (want.empty() || want == "surfaceless")) {
      display = SurfacelessDisplay();
      s.platform = "surfaceless";
    }
    TEVIR_EGL_CHECK(display != EGL_NO_DISPLAY,
                    "eglInitialize (no EGL device or surfaceless display)");
    s.display = display;
  }
  ++s.users;
  *platform = s.platform;
  return s.display;
}

void ReleaseDisplay() {
  SharedDisplay& s = Shared();
  std::lock_guard<std::mutex> lock(s.mutex);
  if (--s.users == 0) {
    eglTerminate(s.display);
    s.display = EGL_NO_DISPLAY;
  }
}

}  // namespace

EglContext::EglContext() {
  display_ = AcquireDisplay(&platform_);
  try {
    Create();
  } catch (...) {
    if (context_ != nullptr) eglDestroyContext(display_, context_);
    ReleaseDisplay();
    throw;
  }
}

void EglContext::Create() {
  EGLDisplay display = display_;
  // No window: ask for pbuffer-capable configs (the default surface type is a window).
  const EGLint config_attribs[] = {EGL_SURFACE_TYPE,
                                   EGL_PBUFFER_BIT,
                                   EGL_RED_SIZE,
                                   8,
                                   EGL_GREEN_SIZE,
                                   8,
                                   EGL_BLUE_SIZE,
                                   8,
                                   EGL_ALPHA_SIZE,
                                   8,
                                   EGL_DEPTH_SIZE,
                                   24,
                                   EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT,
                                   EGL_NONE};
  EGLConfig config = nullptr;
  EGLint num_configs = 0;
  TEVIR_EGL_CHECK(
      eglChooseConfig(display, config_attribs, &config, 1, &num_configs) && num_configs > 0,
      "eglChooseConfig");
  TEVIR_EGL_CHECK(eglBindAPI(EGL_OPENGL_API), "eglBindAPI(EGL_OPENGL_API)");
  // MuJoCo 2.2 renders with the fixed-function pipeline: a compatibility-profile context.
  EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, nullptr);
  TEVIR_EGL_CHECK(context != EGL_NO_CONTEXT, "eglCreateContext");
  context_ = context;
  MakeCurrent();
  const GLubyte* r = glGetString(GL_RENDERER);
  renderer_ = r == nullptr ? "unknown" : reinterpret_cast<const char*>(r);
}

EglContext::~EglContext() {
  if (display_ != nullptr) {
    if (eglGetCurrentContext() == context_) {
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    if (context_ != nullptr) eglDestroyContext(display_, context_);
    ReleaseDisplay();
  }
}

void EglContext::MakeCurrent() {
  // Surfaceless: MuJoCo draws into its own offscreen framebuffer object.
  TEVIR_EGL_CHECK(eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_),
                  "eglMakeCurrent");
}

}  // namespace tevir::sim
