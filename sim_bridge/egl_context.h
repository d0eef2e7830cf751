#pragma once

#include <stdexcept>
#include <string>

namespace tevir::sim {

/// Thrown when EGL cannot give an OpenGL context; what() names the EGL call and error code.
class EglError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A headless OpenGL context through EGL, current on the creating thread: no window, no X
/// server. It tries the EGL device platform first (an NVIDIA GPU, or Mesa's software device)
/// and falls back to Mesa's surfaceless platform (llvmpipe on a CPU). TEVIR_EGL_PLATFORM=device
/// or =surfaceless forces one. Owns the display and context; move-only.
class EglContext {
 public:
  /// Creates the context and makes it current. Throws EglError.
  EglContext();
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  /// Makes the context current on the calling thread.
  void MakeCurrent();
  /// "device" or "surfaceless", and the GL renderer string (e.g. "llvmpipe (LLVM 15.0.6...)").
  const std::string& platform() const { return platform_; }
  const std::string& renderer() const { return renderer_; }

 private:
  void Create();
  void* display_ = nullptr;  // EGLDisplay, shared by every EglContext of the process
  void* context_ = nullptr;  // EGLContext
  std::string platform_;
  std::string renderer_;
};

}  // namespace tevir::sim
