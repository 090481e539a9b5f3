// Sort-last compositing of one frame over the MPI ranks, scalable mode (render.compositing =
// "scalable"): every rank raycasts only its own surface, and the images are depth-composited.
//   1 extract   as in exact mode (compositor.h): the surface particles among the owned fluid
//   2 box       the surface box is all-reduced, so every rank places the same global grid
//   3 field     every rank fills the global grid with its own surface particles (CPU or CUDA,
//               as exact mode) and keeps the sub-box of whole voxels its particles touched, with
//               one far voxel around it (the texture's clamped edge is then "no surface")
//   4 occupancy the coarse occupancy grids (one byte per 1.5-spacing cell) are all-reduced
//               (MAX): the water behind a rank's surface may be another rank's, and a ray that
//               entered the water must go on absorbing through it
//   5 raycast   every rank raycasts its sub-field (rays from its own particle boxes to the
//               volume's exit) to colour and the camera distance of the first surface crossing
//               (raycast.frag.glsl's hit_depth)
//   6 composite binary swap (power-of-two rank counts) or direct send (others) of (depth,
//               colour) pixels, nearest wins, ties to the lower rank (depth_composite.h); the
//               image ends on rank 0
// What the mode gives up: a pixel's colour is the ray of the rank whose surface it meets first,
// so surfaces of other ranks behind the first water a ray crosses (a wave in front of the tank's
// water: the water seen through it) are not seen, a surface's soft edge of another rank in front
// of the first hit adds no tint, and refraction (render.refractions) bends rays only at the
// rank's own surfaces. Near a rank seam the field lacks the other rank's particles within r,
// so the iso-surface and its normals differ there by up to a particle's reach.
// Cost per frame and rank: one image of 8 bytes per pixel sent (in halves, over log2 P rounds)
// or 8 (P - 1) / P bytes per pixel (direct send), the occupancy all-reduce, and rank 0's gather
// of the final image; the raycast of the rank's own share of the surface.
#pragma once

#include <mpi.h>

#include <memory>
#include <string>

#include "render/compositor.h"
#include "render/depth_composite.h"

namespace sph {

// The sub-box of whole voxels of g where field (over g) is below far_value, grown by one voxel
// each side and clipped to g; one voxel at the origin when there is none. Its origin is g's
// origin plus the first index times the voxel, its dims the box's voxels; begin: the first
// index per axis.
FieldGrid fieldSubBox(const FieldGrid& g, const std::vector<float>& field, int begin[3]);
// The values of field (over g) in the sub-box [begin, begin + box.dims), x fastest.
std::vector<float> cropField(const FieldGrid& g, const std::vector<float>& field,
                             const FieldGrid& box, const int begin[3]);

class ScalableCompositor : public Compositor {
 public:
  // Collective over comm. Every rank makes its own EGL context (on its CUDA device when
  // cuda_device >= 0 and one can be made there, else the first EGL device, Mesa's on a machine
  // without a GPU) and fills its field on that device when its backend is CUDA. Throws on every
  // rank when one fails (agreeOnError).
  ScalableCompositor(const RenderSettings& s, MPI_Comm comm, int cuda_device,
                     DepthCompositing algorithm = DepthCompositing::Automatic);
  ~ScalableCompositor() override;
  ScalableCompositor(const ScalableCompositor&) = delete;
  ScalableCompositor& operator=(const ScalableCompositor&) = delete;

  Image render(Backend& b) override;
  // This rank's times; field_ms includes the sub-box's upload, raycast_ms is this rank's own
  // raycast, field_dims its sub-box's voxels. composite_ms: the box and occupancy all-reduces and the image compositing with the
  // gather, each timed after a barrier (so without the waits for the slowest rank's extraction,
  // field or raycast).
  const FrameTimes& times() const override { return m_t; }
  const std::string& description() const override { return m_desc; }
  bool gpuPath() const override { return m_gpu_path; }

 private:
  RenderSettings m_s;
  MPI_Comm m_comm = MPI_COMM_NULL;
  int m_rank = 0, m_size = 1;
  DepthCompositing m_algorithm = DepthCompositing::Automatic;
  bool m_gpu_path = false;
  std::unique_ptr<FrameRenderer> m_r;  // this rank's EGL context and raycaster
  std::unique_ptr<GpuField> m_gpu;     // CUDA backend: this rank's field on its device
  ParticleStore m_host;
  std::string m_desc;
  FrameTimes m_t;
};

}  // namespace sph
