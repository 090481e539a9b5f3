// A headless OpenGL 4.5 core context through EGL, with no window and no X server.
// Order of attempts: the EGL device platform (EGL_EXT_platform_device) and, when a CUDA device
// is given, only the EGL device that EGL_NV_device_cuda maps to it (on a GPU node the device list
// also holds Mesa's software device, so device 0 may be the wrong one); then Mesa's surfaceless
// platform (EGL_MESA_platform_surfaceless), which gives llvmpipe on a machine without a GPU.
// Rendering goes into framebuffer objects (raycaster.h); the context has no default surface.
#pragma once

#include <string>

namespace sph {

class EglContext {
 public:
  // cuda_device >= 0: the context must live on that CUDA device (for CUDA-OpenGL interop).
  // Throws std::runtime_error listing what was tried when no context can be made.
  explicit EglContext(int cuda_device = -1);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  void makeCurrent();
  // "EGL device 1 (CUDA 0): NVIDIA H100 ... / 4.5.0 NVIDIA 570" or "surfaceless: llvmpipe ...".
  const std::string& description() const { return m_desc; }
  // The context runs on the requested CUDA device (interop possible).
  bool onCudaDevice() const { return m_cuda_device >= 0; }

 private:
  void* m_display = nullptr;
  void* m_context = nullptr;
  int m_cuda_device = -1;
  std::string m_desc;
};

}  // namespace sph
