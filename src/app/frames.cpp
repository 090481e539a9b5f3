#include "app/frames.h"

#include <fmt/format.h>

#include <chrono>
#include <filesystem>

#include "core/config.h"
#include "core/log.h"
#include "core/mpi_check.h"
#ifdef SPH_HAVE_EGL
#include "render/compositor.h"
#include "render/frame_renderer.h"
#endif

namespace sph::app {

#ifdef SPH_HAVE_EGL
bool renderAvailable() { return true; }
std::string renderUnavailableReason() { return ""; }

struct FrameWriter::Impl {
  std::string dir;
  std::unique_ptr<FrameRenderer> r;     // one rank
  std::unique_ptr<Compositor> c;        // several ranks (render.compositing)
  bool root = true;
  FrameTotals totals;
};

namespace {

void makeFrameDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw ConfigError(fmt::format("cannot create frame folder '{}': {}", dir, ec.message()));
}

}  // namespace

FrameWriter::FrameWriter(const SceneConfig& cfg, const std::string& dir, Backend& backend)
    : FrameWriter(cfg, dir, backend, MPI_COMM_NULL, backend.name() == "cuda" ? 0 : -1) {}

FrameWriter::FrameWriter(const SceneConfig& cfg, const std::string& dir, Backend& backend,
                         MPI_Comm comm, int device)
    : m(std::make_unique<Impl>()) {
  m->dir = dir;
  if (backend.name() != "cuda") device = -1;
  const int ranks = comm == MPI_COMM_NULL ? 1 : mpiSize(comm);
  if (ranks > 1) {
    // Rank 0 writes the frames; its folder error is every rank's.
    m->root = mpiRank(comm) == 0;
    char msg[512] = {0};
    if (m->root) {
      try {
        makeFrameDir(dir);
      } catch (const ConfigError& e) {
        std::snprintf(msg, sizeof msg, "%s", e.what());
      }
    }
    MPI_CHECK(MPI_Bcast(msg, sizeof msg, MPI_CHAR, 0, comm));
    if (msg[0]) throw ConfigError(msg);
    m->c = makeCompositor(cfg.render_compositing, cfg.render_depth_compositing,
                          renderSettings(cfg), comm, device);
    logInfo(fmt::format("frames: {}x{} every {} steps into {} ({}; {} path; composited over {} "
                        "ranks, render.compositing = \"{}\")",
                        cfg.render_width, cfg.render_height, cfg.render_interval, dir,
                        m->c->description(), m->c->gpuPath() ? "CUDA field" : "CPU field", ranks,
                        cfg.render_compositing));
    return;
  }
  makeFrameDir(dir);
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
  const Image img = m->c ? m->c->render(backend) : m->r->render(backend);
  if (!m->root) return "";
  const FrameTimes& t = m->c ? m->c->times() : m->r->times();
  const std::string path = m->dir + "/" + frameName(step);
  const auto t0 = std::chrono::steady_clock::now();
  writePng(path, img);
  const double png_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  FrameTotals& s = m->totals;
  ++s.frames;
  s.extract_ms += t.extract_ms, s.field_ms += t.field_ms, s.composite_ms += t.composite_ms;
  s.raycast_ms += t.raycast_ms, s.write_ms += png_ms;
  logInfo(fmt::format("frame {} -> {}: {} surface particles, field {}x{}x{}; ms: extract {:.2f} "
                      "field {:.2f} composite {:.2f} raycast {:.2f} png {:.2f}",
                      step, path, t.surface_particles, t.field_dims[0], t.field_dims[1],
                      t.field_dims[2], t.extract_ms, t.field_ms, t.composite_ms, t.raycast_ms,
                      png_ms));
  return path;
}

std::string FrameWriter::description() const {
  return m->c ? m->c->description() : m->r->description();
}

const FrameTotals& FrameWriter::totals() const { return m->totals; }

#else
bool renderAvailable() { return false; }
std::string renderUnavailableReason() {
  return "this build has no renderer (configured with SPH_ENABLE_EGL=OFF, or EGL/OpenGL/libpng "
         "were not found)";
}

struct FrameWriter::Impl {
  FrameTotals totals;
};

FrameWriter::FrameWriter(const SceneConfig& cfg, const std::string& dir, Backend& b)
    : FrameWriter(cfg, dir, b, MPI_COMM_NULL, -1) {}
FrameWriter::FrameWriter(const SceneConfig& cfg, const std::string&, Backend&, MPI_Comm, int) {
  throw ConfigError(fmt::format("render.interval = {} asks for frames, but {}; set "
                                "render.interval = 0",
                                cfg.render_interval, renderUnavailableReason()));
}
FrameWriter::~FrameWriter() = default;
std::string FrameWriter::write(long long, Backend&) { return ""; }
std::string FrameWriter::description() const { return ""; }
const FrameTotals& FrameWriter::totals() const { return m->totals; }
#endif

}  // namespace sph::app
