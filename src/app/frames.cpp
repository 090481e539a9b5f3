#include "app/frames.h"

#include <fmt/format.h>

#include <filesystem>

#include "core/config.h"
#include "core/log.h"
#ifdef SPH_HAVE_EGL
#include "render/frame_renderer.h"
#endif

namespace sph::app {

#ifdef SPH_HAVE_EGL
bool renderAvailable() { return true; }
std::string renderUnavailableReason() { return ""; }

struct FrameWriter::Impl {
  std::string dir;
  std::unique_ptr<FrameRenderer> r;
};

FrameWriter::FrameWriter(const SceneConfig& cfg, const std::string& dir, Backend& backend)
    : m(std::make_unique<Impl>()) {
  m->dir = dir;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw ConfigError(fmt::format("cannot create frame folder '{}': {}", dir, ec.message()));
  const int device = backend.name() == "cuda" ? 0 : -1;
  if (device >= 0) {
    try {
      m->r = std::make_unique<FrameRenderer>(renderSettings(cfg), device);
    } catch (const std::exception& e) {
      logInfo(fmt::format("frames: no EGL context on CUDA device {} ({}); using the CPU field "
                          "path",
                          device, e.what()));
    }
  }
  if (!m->r) m->r = std::make_unique<FrameRenderer>(renderSettings(cfg), -1);
  logInfo(fmt::format("frames: {}x{} every {} steps into {} ({}; {} path)", cfg.render_width,
                      cfg.render_height, cfg.render_interval, dir, m->r->description(),
                      m->r->gpuPath() ? "CUDA-OpenGL interop" : "CPU field"));
}

FrameWriter::~FrameWriter() = default;

std::string FrameWriter::write(long long step, Backend& backend) {
  const Image img = m->r->render(backend);
  const std::string path = m->dir + "/" + frameName(step);
  writePng(path, img);
  return path;
}

std::string FrameWriter::description() const { return m->r->description(); }

#else
bool renderAvailable() { return false; }
std::string renderUnavailableReason() {
  return "this build has no renderer (configured with SPH_ENABLE_EGL=OFF, or EGL/OpenGL/libpng "
         "were not found)";
}

struct FrameWriter::Impl {};

FrameWriter::FrameWriter(const SceneConfig& cfg, const std::string&, Backend&) {
  throw ConfigError(fmt::format("render.interval = {} asks for frames, but {}; set "
                                "render.interval = 0",
                                cfg.render_interval, renderUnavailableReason()));
}
FrameWriter::~FrameWriter() = default;
std::string FrameWriter::write(long long, Backend&) { return ""; }
std::string FrameWriter::description() const { return ""; }
#endif

}  // namespace sph::app
