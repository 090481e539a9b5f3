// Sort-last compositing of one frame over the MPI ranks of a run (render.compositing): the
// interface both modes share, and the exact mode (the scalable one: scalable_compositor.h).
// Exact mode (render.compositing = "exact"): the frame is bitwise the one-rank frame:
//   1 extract   every rank takes the surface particles among its owned fluid particles; their
//               flag depends on the neighbours, which the ghosts supply (at the positions of
//               the step's end: Simulation::refreshGhostPositions), summed in the one-rank order
//   2 box       the surface box is all-reduced (min of lo, max of hi: exact), so every rank
//               places the same global grid (frameGrid, as one rank does)
//   3 field     every rank fills the whole global grid with its own surface particles (the CPU
//               rasteriser or the CUDA one, as the one-rank path of that backend), and its fluid
//               particles' occupancy
//   4 composite the per-voxel minimum over the ranks onto rank 0 (MPI_MIN on floats is exact:
//               the field is a minimum over surface particles of values that do not depend on
//               the rank), the occupancy as a maximum (an OR), the surface points gathered in
//               rank order (the ranks own consecutive (key, id) ranges, so this is the one-rank
//               order)
//   5 raycast   rank 0 uploads them and raycasts with every effect (FrameRenderer::raycastHost)
// Cost: each rank sends the whole field (dims^3 floats) and occupancy to rank 0 per frame.
#pragma once

#include <mpi.h>

#include <memory>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "core/particle_store.h"
#include "render/frame_renderer.h"

namespace sph {

class GpuField;

class Compositor {
 public:
  virtual ~Compositor() = default;
  // Collective: the frame of the backends' current state on rank 0, an empty image elsewhere.
  // The ghosts must hold their owners' positions (Simulation::refreshGhostPositions).
  virtual Image render(Backend& b) = 0;
  // This rank's times of the last frame (composite_ms: see each mode).
  virtual const FrameTimes& times() const = 0;
  virtual const std::string& description() const = 0;  // rank 0's renderer, the mode's details
  virtual bool gpuPath() const = 0;                      // fields filled by CUDA
};

// mode: "exact" or "scalable" (render.compositing); depth: "auto", "binary_swap" or
// "direct_send" (render.depth_compositing, scalable mode only). Collective; throws on every
// rank when one cannot set up (see the constructors).
std::unique_ptr<Compositor> makeCompositor(const std::string& mode, const std::string& depth,
                                           const RenderSettings& s, MPI_Comm comm,
                                           int cuda_device);

// A failure on any rank (a non-empty error) becomes a std::runtime_error on every rank, with
// the message of the lowest failing rank, so that no rank goes on to the frame's collectives
// alone. Collective.
void agreeOnError(MPI_Comm comm, const std::string& error);

// Steps 1-3 of both modes on this rank: its surface particles (owned fluid only; ghosts are never
// flagged), the global grid from the all-reduced surface box (lo by MIN, hi by MIN of -hi:
// exact; as one rank places it, frameGrid), and this rank's field, fluid occupancy and surface
// points over that grid, by CUDA (gpu, the backend's device arrays) or on the host (host
// receives the backend's particles). Sets t.extract_ms, t.surface_particles (this rank's) and
// t.field_ms (the box and the field, less the all-reduce). barrier: the all-reduce is timed
// after one (without the wait for the slowest rank's extraction). Collective.
struct RankField {
  FieldGrid grid;
  float cell[3] = {0, 0, 0};  // occupancy cell size (m) and cells per axis
  int occ_dims[3] = {0, 0, 0};
  std::vector<float> field, points;
  std::vector<std::uint8_t> occ;
  std::size_t count = 0;          // this rank's surface particles
  unsigned long long total = 0;   // every rank's
  double reduce_ms = 0;           // the box's all-reduce
};
RankField fillRankField(Backend& b, const RenderSettings& s, MPI_Comm comm, bool gpu_path,
                        GpuField* gpu, ParticleStore& host, bool barrier, FrameTimes& t);

class ExactCompositor : public Compositor {
 public:
  // Collective over comm. cuda_device >= 0 (a CUDA backend on every rank): rank 0 tries an EGL
  // context on that device, as one rank does; when it gets one every rank fills its field on its
  // own device (this rank's cuda_device), otherwise every rank takes the CPU field path. Throws
  // std::runtime_error on every rank when rank 0 cannot make a context (its message) or a rank
  // cannot set up its field.
  ExactCompositor(const RenderSettings& s, MPI_Comm comm, int cuda_device);
  ~ExactCompositor() override;
  ExactCompositor(const ExactCompositor&) = delete;
  ExactCompositor& operator=(const ExactCompositor&) = delete;

  // Collective: the frame of the backends' current state on rank 0, an empty image elsewhere.
  // The ghosts must hold their owners' positions (Simulation::refreshGhostPositions).
  Image render(Backend& b) override;

  // This rank's times of the last frame; raycast_ms only on rank 0. composite_ms: the
  // reductions and the gather (on rank 0 this includes waiting for the slowest rank's field).
  const FrameTimes& times() const override { return m_t; }
  const std::string& description() const override { return m_desc; }  // rank 0's renderer
  bool gpuPath() const override { return m_gpu_path; }

 private:
  RenderSettings m_s;
  MPI_Comm m_comm = MPI_COMM_NULL;
  int m_rank = 0, m_size = 1;
  bool m_gpu_path = false;
  std::unique_ptr<FrameRenderer> m_root;  // rank 0: EGL context and raycaster
  std::unique_ptr<GpuField> m_gpu;        // GPU path: this rank's field on its device
  ParticleStore m_host;                   // CPU path: the backend's particles
  std::string m_desc;
  FrameTimes m_t;
};

}  // namespace sph
