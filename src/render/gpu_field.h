// The distance field on the GPU (paper 4.2) and its hand-over to OpenGL through CUDA-OpenGL
// interop: the field, the occupancy grid and the surface points are computed in device buffers
// and copied device-to-device into the registered 3D textures and vertex buffer, never through
// host memory. Needs the EGL context to run on the same CUDA device (EglContext(cuda_device)).
// No CUDA headers here (STYLE.md 2): device pointers pass as void*.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "distance_field.cuh"

namespace sph {

class GpuField {
 public:
  explicit GpuField(int device);
  ~GpuField();
  GpuField(const GpuField&) = delete;
  GpuField& operator=(const GpuField&) = delete;

  // Box of the surface particles (pos: float4 by sorted index), as surfaceBounds() on the host.
  void surfaceBounds(const void* pos, const uint32_t* idx, std::size_t count, float r, float lo[3],
                     float hi[3]);
  // Field for the surface particles into the device buffer (kept for downloadField()).
  void computeField(const FieldGrid& g, const void* pos, const uint32_t* idx, std::size_t count);
  // Occupancy of all fluid particles (pos, vel: float4 by sorted index) into the device buffer.
  void computeOccupancy(const void* pos, const void* vel, std::size_t n, const float origin[3],
                        const float cell[3], const int dims[3]);
  // Surface positions into the device point buffer.
  void gatherPoints(const void* pos, const uint32_t* idx, std::size_t count);

  // Interop: (re)register the GL objects when they were recreated, then copy the device buffers
  // into them (device to device).
  void registerTextures(unsigned field_tex, unsigned occ_tex);
  void registerPointBuffer(unsigned vbo);
  void copyToGl(std::size_t points);
  void synchronize();

  // Tests: the field from host positions, and the field back on the host (also the compositor).
  void computeFieldFromHost(const FieldGrid& g, const float* x, const float* y, const float* z,
                            const uint32_t* idx, std::size_t count);
  std::vector<float> downloadField() const;
  // The occupancy grid and the first `count` surface points (xyz) back on the host: the
  // compositor (compositor.h) reduces them over the ranks.
  std::vector<uint8_t> downloadOccupancy() const;
  std::vector<float> downloadPoints(std::size_t count) const;

 private:
  int m_device;
  void* m_stream = nullptr;
  FieldGrid m_grid{};
  int m_occ_dims[3] = {0, 0, 0};
  float* m_field = nullptr;
  std::size_t m_field_cap = 0;
  uint8_t* m_occ = nullptr;
  std::size_t m_occ_cap = 0;
  float* m_points = nullptr;
  std::size_t m_points_cap = 0;
  int* m_bounds = nullptr;
  void* m_res_field = nullptr;
  void* m_res_occ = nullptr;
  void* m_res_points = nullptr;
  void* m_host_pos = nullptr;  // tests: uploaded positions / indices
  void* m_host_idx = nullptr;
};

}  // namespace sph
