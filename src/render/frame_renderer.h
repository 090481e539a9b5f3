// One frame of the free surface (paper section 4): surface particles (the backend, 4.1), the
// partial distance field (4.2) and raycasting (4.3). Two paths:
//   GPU: a CUDA backend and an EGL context on the same device; extraction, field, occupancy and
//        the surface points stay on the device and reach OpenGL through CUDA-OpenGL interop.
//   CPU: surface indices and positions on the host, the CPU field, uploaded to the textures.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "core/particle_store.h"
#include "render/png_io.h"
#include "render/raycast_stats.h"
#include "render/render_settings.h"

namespace sph {

class EglContext;
class Raycaster;
class GpuField;

struct FrameTimes {
  double extract_ms = 0, field_ms = 0, raycast_ms = 0;  // wall clock, each stage waited for
  double composite_ms = 0;  // several ranks: the reductions / the image compositing (compositor.h)
  RaycastParts parts{};     // raycast_ms by part: the passes' GPU times, the read-back
  RaySamples samples{};     // with countSamples(true): what the rays took
  std::size_t surface_particles = 0;
  int field_dims[3] = {0, 0, 0};
};

// The stages a frame's data goes through, shared by the one-rank paths below and the
// compositor (compositor.h), so that both place the grid and fill it the same way.
// The field grid for the surface box [lo, hi] (surfaceBounds(); lo = hi = 0 when there is no
// surface), or over the domain with render.field_bounds = "domain".
FieldGrid frameGrid(const RenderSettings& s, const float lo[3], const float hi[3]);
// The coarse occupancy grid over the field's box: cells of about s.occupancy_cell.
void occupancyGrid(const RenderSettings& s, const FieldGrid& g, float cell[3], int dims[3]);
// Occupancy of the fluid particles of s (kind == kFluid: ghosts and walls left out).
std::vector<uint8_t> hostOccupancy(const ParticleStore& s, const FieldGrid& g,
                                   const float cell[3], const int dims[3]);
// Surface positions xyz, in the order of `surface`.
std::vector<float> surfacePoints(const ParticleStore& s, const std::vector<uint32_t>& surface);

class FrameRenderer {
 public:
  // cuda_device >= 0 asks for the GPU path (the EGL context then must be on that device).
  // depth_output: the raycaster also gives the hit depth (raycastDepth(), scalable compositing).
  FrameRenderer(const RenderSettings& s, int cuda_device = -1, bool depth_output = false);
  ~FrameRenderer();

  // The backend's current state (after buildNeighbours): GPU path when it is a CUDA backend and
  // the renderer was made for its device, else the CPU path through download().
  Image render(Backend& b);
  // CPU path from host particles (sorted or not) and the indices of their surface particles.
  Image renderHost(const ParticleStore& s, const std::vector<uint32_t>& surface);
  // Raycasts a frame whose field (x fastest), occupancy and surface points (xyz) are given on
  // the host; the last stage of renderHost() and of the compositor's rank 0.
  Image raycastHost(const FieldGrid& g, const int occ_dims[3], const float* field,
                    const uint8_t* occ, const float* points, std::size_t n_points);
  // Scalable compositing (scalable_compositor.h): one rank's field over field_box (a box of
  // whole voxels of the global grid g) with the global occupancy, its colour and, in depth, the
  // camera distance of each pixel's first surface crossing (raycast.frag.glsl's hit_depth).
  // Needs depth_output.
  Image raycastDepth(const FieldGrid& g, const FieldGrid& field_box, const int occ_dims[3],
                     const float* field, const uint8_t* occ, const float* points,
                     std::size_t n_points, std::vector<float>& depth);

  const FrameTimes& times() const { return m_t; }
  // Count the raycast's samples into times().samples (atomics: not for timed frames).
  void countSamples(bool on);
  const std::string& description() const;
  bool gpuPath() const { return m_gpu != nullptr; }

 private:
  // The raycast with its times (raycast_ms, parts, samples); depth as in Raycaster::render.
  Image timedRaycast(std::vector<float>* depth = nullptr);

  RenderSettings m_s;
  std::unique_ptr<EglContext> m_ctx;
  std::unique_ptr<Raycaster> m_rc;
  std::unique_ptr<GpuField> m_gpu;
  ParticleStore m_host;
  FrameTimes m_t;
  bool m_registered = false;
};

// frames/frame_000123.png
std::string frameName(long long step);

}  // namespace sph
