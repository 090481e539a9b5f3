// One frame of the free surface (paper section 4): surface particles (the backend, 4.1), the
// partial distance field (4.2) and raycasting (4.3). Two paths:
//   GPU: a CUDA backend and an EGL context on the same device; extraction, field, occupancy and
//        the surface points stay on the device and reach OpenGL through CUDA-OpenGL interop.
//   CPU: surface indices and positions on the host, the CPU field, uploaded to the textures.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "core/particle_store.h"
#include "render/png_io.h"
#include "render/render_settings.h"

namespace sph {

class EglContext;
class Raycaster;
class GpuField;

struct FrameTimes {
  double extract_ms = 0, field_ms = 0, raycast_ms = 0;  // wall clock, each stage waited for
  std::size_t surface_particles = 0;
  int field_dims[3] = {0, 0, 0};
};

class FrameRenderer {
 public:
  // cuda_device >= 0 asks for the GPU path (the EGL context then must be on that device).
  FrameRenderer(const RenderSettings& s, int cuda_device = -1);
  ~FrameRenderer();

  // The backend's current state (after buildNeighbours): GPU path when it is a CUDA backend and
  // the renderer was made for its device, else the CPU path through download().
  Image render(Backend& b);
  // CPU path from host particles (sorted or not) and the indices of their surface particles.
  Image renderHost(const ParticleStore& s, const std::vector<uint32_t>& surface);

  const FrameTimes& times() const { return m_t; }
  const std::string& description() const;
  bool gpuPath() const { return m_gpu != nullptr; }

 private:
  RenderSettings m_s;
  std::unique_ptr<EglContext> m_ctx;
  std::unique_ptr<Raycaster> m_rc;
  std::unique_ptr<GpuField> m_gpu;
  ParticleStore m_host;
  FrameTimes m_t;
  bool m_registered = false;
  FieldGrid gridFor(const float lo[3], const float hi[3]) const;
  void occupancyGrid(const FieldGrid& g, float cell[3], int dims[3]) const;
};

// frames/frame_000123.png
std::string frameName(long long step);

}  // namespace sph
