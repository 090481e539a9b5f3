#include "render/egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <fmt/format.h>

#include <cstring>
#include <stdexcept>
#include <vector>

#ifndef EGL_CUDA_DEVICE_NV
#define EGL_CUDA_DEVICE_NV 0x323A
#endif
#ifndef EGL_PLATFORM_SURFACELESS_MESA
#define EGL_PLATFORM_SURFACELESS_MESA 0x31DD
#endif

namespace sph {

namespace {

bool hasExtension(const char* list, const char* name) {
  if (!list) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

template <class F>
F proc(const char* name) {
  return reinterpret_cast<F>(eglGetProcAddress(name));
}

std::string eglErrorText() { return fmt::format("EGL error 0x{:04x}", eglGetError()); }

// Initialises dpy and makes a 4.5 core context current on it; "" on success, else why not.
std::string tryDisplay(EGLDisplay dpy, EGLContext& ctx) {
  if (dpy == EGL_NO_DISPLAY) return "no display (" + eglErrorText() + ")";
  EGLint major = 0, minor = 0;
  if (!eglInitialize(dpy, &major, &minor)) return "eglInitialize failed (" + eglErrorText() + ")";
  if (!eglBindAPI(EGL_OPENGL_API)) return "eglBindAPI(OpenGL) failed (" + eglErrorText() + ")";
  const EGLint cfg_attr[] = {EGL_SURFACE_TYPE,    EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                             EGL_OPENGL_BIT,      EGL_RED_SIZE,    8,
                             EGL_GREEN_SIZE,      8,               EGL_BLUE_SIZE,
                             8,                   EGL_NONE};
  EGLConfig cfg = nullptr;
  EGLint ncfg = 0;
  if (!eglChooseConfig(dpy, cfg_attr, &cfg, 1, &ncfg) || ncfg < 1) {
    if (!hasExtension(eglQueryString(dpy, EGL_EXTENSIONS), "EGL_KHR_no_config_context"))
      return "no OpenGL-renderable config";
    cfg = nullptr;  // EGL_NO_CONFIG_KHR
  }
  const EGLint ctx_attr[] = {EGL_CONTEXT_MAJOR_VERSION,       4,
                             EGL_CONTEXT_MINOR_VERSION,       5,
                             EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                             EGL_NONE};
  ctx = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, ctx_attr);
  if (ctx == EGL_NO_CONTEXT) {
    const std::string e = eglErrorText();
    eglTerminate(dpy);
    return "no OpenGL 4.5 core context (" + e + ")";
  }
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
    const std::string e = eglErrorText();
    eglDestroyContext(dpy, ctx);
    eglTerminate(dpy);
    ctx = EGL_NO_CONTEXT;
    return "eglMakeCurrent without a surface failed (" + e + ")";
  }
  return "";
}

std::string glDescription() {
  const auto* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const auto* v = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return fmt::format("{} / OpenGL {}", r ? r : "?", v ? v : "?");
}

}  // namespace

EglContext::EglContext(int cuda_device) {
  std::vector<std::string> tried;
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto getPlatformDisplay = proc<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  EGLContext ctx = EGL_NO_CONTEXT;

  // 1. The device platform.
  auto queryDevices = proc<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
  auto queryDeviceAttrib = proc<PFNEGLQUERYDEVICEATTRIBEXTPROC>("eglQueryDeviceAttribEXT");
  auto queryDeviceString = proc<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
  if (getPlatformDisplay && queryDevices && hasExtension(client_ext, "EGL_EXT_platform_device")) {
    EGLint count = 0;
    queryDevices(0, nullptr, &count);
    std::vector<EGLDeviceEXT> devices(std::size_t(std::max(count, 0)));
    if (count > 0) queryDevices(count, devices.data(), &count);
    for (EGLint d = 0; d < count; ++d) {
      const char* ext = queryDeviceString ? queryDeviceString(devices[d], EGL_EXTENSIONS) : nullptr;
      EGLAttrib cuda = -1;
      const bool has_cuda = hasExtension(ext, "EGL_NV_device_cuda") && queryDeviceAttrib &&
                            queryDeviceAttrib(devices[d], EGL_CUDA_DEVICE_NV, &cuda);
      if (cuda_device >= 0 && (!has_cuda || cuda != cuda_device)) {
        tried.push_back(fmt::format("EGL device {}: not CUDA device {}", d, cuda_device));
        continue;
      }
      EGLDisplay dpy = getPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[d], nullptr);
      const std::string why = tryDisplay(dpy, ctx);
      if (why.empty()) {
        m_display = dpy;
        m_context = ctx;
        m_cuda_device = cuda_device;
        m_desc = fmt::format("EGL device {}{}: {}", d,
                             has_cuda ? fmt::format(" (CUDA {})", cuda) : "", glDescription());
        return;
      }
      tried.push_back(fmt::format("EGL device {}: {}", d, why));
    }
  } else {
    tried.push_back("EGL_EXT_platform_device not available");
  }

  // 2. Mesa's surfaceless platform (no interop with CUDA).
  if (cuda_device < 0 && getPlatformDisplay &&
      hasExtension(client_ext, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay dpy = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    const std::string why = tryDisplay(dpy, ctx);
    if (why.empty()) {
      m_display = dpy;
      m_context = ctx;
      m_desc = "surfaceless: " + glDescription();
      return;
    }
    tried.push_back("surfaceless: " + why);
  } else if (cuda_device < 0) {
    tried.push_back("EGL_MESA_platform_surfaceless not available");
  }
  std::string all;
  for (const auto& t : tried) all += "\n  " + t;
  throw std::runtime_error(
      fmt::format("no headless OpenGL 4.5 core context{}; tried:{}",
                  cuda_device >= 0 ? fmt::format(" on CUDA device {}", cuda_device) : "", all));
}

EglContext::~EglContext() {
  auto dpy = static_cast<EGLDisplay>(m_display);
  if (dpy != EGL_NO_DISPLAY && dpy) {
    eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (m_context) eglDestroyContext(dpy, static_cast<EGLContext>(m_context));
    eglTerminate(dpy);
  }
}

void EglContext::makeCurrent() {
  if (!eglMakeCurrent(static_cast<EGLDisplay>(m_display), EGL_NO_SURFACE, EGL_NO_SURFACE,
                      static_cast<EGLContext>(m_context)))
    throw std::runtime_error("eglMakeCurrent failed (" + eglErrorText() + ")");
}

}  // namespace sph
