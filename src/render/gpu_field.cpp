#include "render/gpu_field.h"

#include <cuda_gl_interop.h>
#include <cuda_runtime.h>

#include <algorithm>
#include <cstring>

#include "cuda_check.cuh"
#include "distance_field_launch.cuh"

namespace sph {

namespace {

cudaStream_t S(void* s) { return static_cast<cudaStream_t>(s); }

template <class T>
void grow(T*& p, std::size_t& cap, std::size_t n) {
  if (n <= cap && p) return;
  if (p) CUDA_CHECK(cudaFree(p));
  cap = std::max<std::size_t>(n, 1);
  CUDA_CHECK(cudaMalloc(&p, cap * sizeof(T)));
}

float orderedToFloat(int i) {
  const int b = i >= 0 ? i : i ^ 0x7FFFFFFF;
  float f;
  std::memcpy(&f, &b, sizeof f);
  return f;
}

void unregister(void*& r) {
  if (r) cudaGraphicsUnregisterResource(static_cast<cudaGraphicsResource_t>(r));
  r = nullptr;
}

}  // namespace

GpuField::GpuField(int device) : m_device(device) {
  CUDA_CHECK(cudaSetDevice(device));
  cudaStream_t s;
  CUDA_CHECK(cudaStreamCreateWithFlags(&s, cudaStreamNonBlocking));
  m_stream = s;
  CUDA_CHECK(cudaMalloc(&m_bounds, 6 * sizeof(int)));
}

GpuField::~GpuField() {
  unregister(m_res_field);
  unregister(m_res_occ);
  unregister(m_res_points);
  for (void* p : {(void*)m_field, (void*)m_occ, (void*)m_points, (void*)m_bounds, m_host_pos,
                  m_host_idx})
    if (p) cudaFree(p);
  if (m_stream) cudaStreamDestroy(S(m_stream));
}

void GpuField::surfaceBounds(const void* pos, const uint32_t* idx, std::size_t count, float r,
                             float lo[3], float hi[3]) {
  for (int a = 0; a < 3; ++a) lo[a] = hi[a] = 0.0f;
  if (count == 0) return;
  launchSurfaceBounds(static_cast<const float4*>(pos), idx, count, m_bounds, S(m_stream));
  int h[6];
  CUDA_CHECK(cudaMemcpyAsync(h, m_bounds, sizeof h, cudaMemcpyDeviceToHost, S(m_stream)));
  CUDA_CHECK(cudaStreamSynchronize(S(m_stream)));
  const float margin = 2.0f * r;
  for (int a = 0; a < 3; ++a) {
    lo[a] = orderedToFloat(h[a]) - margin;
    hi[a] = orderedToFloat(h[3 + a]) + margin;
  }
}

void GpuField::computeField(const FieldGrid& g, const void* pos, const uint32_t* idx,
                            std::size_t count) {
  m_grid = g;
  const std::size_t voxels = std::size_t(g.dims[0]) * g.dims[1] * g.dims[2];
  grow(m_field, m_field_cap, voxels);
  launchFieldFill(m_field, voxels, g.far_value, S(m_stream));
  launchFieldRasterise(g, static_cast<const float4*>(pos), idx, count, m_field, S(m_stream));
}

void GpuField::computeOccupancy(const void* pos, const void* vel, std::size_t n,
                                const float origin[3], const float cell[3], const int dims[3]) {
  std::copy(dims, dims + 3, m_occ_dims);
  grow(m_occ, m_occ_cap, std::size_t(dims[0]) * dims[1] * dims[2]);
  launchOccupancy(static_cast<const float4*>(pos), static_cast<const float4*>(vel), n, origin,
                  cell, dims, m_occ, S(m_stream));
}

void GpuField::gatherPoints(const void* pos, const uint32_t* idx, std::size_t count) {
  grow(m_points, m_points_cap, 3 * count);
  launchGatherPoints(static_cast<const float4*>(pos), idx, count, m_points, S(m_stream));
}

void GpuField::registerTextures(unsigned field_tex, unsigned occ_tex) {
  unregister(m_res_field);
  unregister(m_res_occ);
  cudaGraphicsResource_t r1 = nullptr, r2 = nullptr;
  CUDA_CHECK(cudaGraphicsGLRegisterImage(&r1, field_tex, GL_TEXTURE_3D,
                                         cudaGraphicsRegisterFlagsWriteDiscard));
  m_res_field = r1;
  CUDA_CHECK(cudaGraphicsGLRegisterImage(&r2, occ_tex, GL_TEXTURE_3D,
                                         cudaGraphicsRegisterFlagsWriteDiscard));
  m_res_occ = r2;
}

void GpuField::registerPointBuffer(unsigned vbo) {
  unregister(m_res_points);
  cudaGraphicsResource_t r = nullptr;
  CUDA_CHECK(cudaGraphicsGLRegisterBuffer(&r, vbo, cudaGraphicsRegisterFlagsWriteDiscard));
  m_res_points = r;
}

void GpuField::copyToGl(std::size_t points) {
  cudaGraphicsResource_t res[3] = {static_cast<cudaGraphicsResource_t>(m_res_field),
                                   static_cast<cudaGraphicsResource_t>(m_res_occ),
                                   static_cast<cudaGraphicsResource_t>(m_res_points)};
  const int nres = m_res_points ? 3 : 2;
  CUDA_CHECK(cudaGraphicsMapResources(nres, res, S(m_stream)));
  auto copy3d = [&](cudaGraphicsResource_t r, const void* src, std::size_t elem, const int* d) {
    cudaArray_t arr = nullptr;
    CUDA_CHECK(cudaGraphicsSubResourceGetMappedArray(&arr, r, 0, 0));
    cudaMemcpy3DParms p{};
    p.srcPtr = make_cudaPitchedPtr(const_cast<void*>(src), std::size_t(d[0]) * elem,
                                   std::size_t(d[0]), std::size_t(d[1]));
    p.dstArray = arr;
    p.extent = make_cudaExtent(std::size_t(d[0]), std::size_t(d[1]), std::size_t(d[2]));
    p.kind = cudaMemcpyDeviceToDevice;
    CUDA_CHECK(cudaMemcpy3DAsync(&p, S(m_stream)));
  };
  copy3d(res[0], m_field, sizeof(float), m_grid.dims);
  copy3d(res[1], m_occ, 1, m_occ_dims);
  if (nres == 3 && points > 0) {
    void* ptr = nullptr;
    std::size_t bytes = 0;
    CUDA_CHECK(cudaGraphicsResourceGetMappedPointer(&ptr, &bytes, res[2]));
    CUDA_CHECK(cudaMemcpyAsync(ptr, m_points, std::min(bytes, points * 3 * sizeof(float)),
                               cudaMemcpyDeviceToDevice, S(m_stream)));
  }
  CUDA_CHECK(cudaGraphicsUnmapResources(nres, res, S(m_stream)));
}

void GpuField::synchronize() { CUDA_CHECK(cudaStreamSynchronize(S(m_stream))); }

void GpuField::computeFieldFromHost(const FieldGrid& g, const float* x, const float* y,
                                    const float* z, const uint32_t* idx, std::size_t count) {
  std::size_t n = 0;
  for (std::size_t k = 0; k < count; ++k) n = std::max<std::size_t>(n, idx[k] + 1);
  std::vector<float4> pos(n);
  for (std::size_t i = 0; i < n; ++i) pos[i] = make_float4(x[i], y[i], z[i], 0.0f);
  if (m_host_pos) cudaFree(m_host_pos);
  if (m_host_idx) cudaFree(m_host_idx);
  CUDA_CHECK(cudaMalloc(&m_host_pos, std::max<std::size_t>(n, 1) * sizeof(float4)));
  CUDA_CHECK(cudaMalloc(&m_host_idx, std::max<std::size_t>(count, 1) * sizeof(uint32_t)));
  if (n) CUDA_CHECK(cudaMemcpy(m_host_pos, pos.data(), n * sizeof(float4), cudaMemcpyHostToDevice));
  if (count)
    CUDA_CHECK(cudaMemcpy(m_host_idx, idx, count * sizeof(uint32_t), cudaMemcpyHostToDevice));
  computeField(g, m_host_pos, static_cast<const uint32_t*>(m_host_idx), count);
  synchronize();
}

std::vector<float> GpuField::downloadField() const {
  std::vector<float> out(std::size_t(m_grid.dims[0]) * m_grid.dims[1] * m_grid.dims[2]);
  CUDA_CHECK(cudaStreamSynchronize(S(m_stream)));
  CUDA_CHECK(cudaMemcpy(out.data(), m_field, out.size() * sizeof(float), cudaMemcpyDeviceToHost));
  return out;
}

std::vector<uint8_t> GpuField::downloadOccupancy() const {
  const std::size_t n = std::size_t(m_occ_dims[0]) * m_occ_dims[1] * m_occ_dims[2];
  std::vector<uint8_t> out(n);
  CUDA_CHECK(cudaStreamSynchronize(S(m_stream)));
  if (!out.empty())
    CUDA_CHECK(cudaMemcpy(out.data(), m_occ, out.size(), cudaMemcpyDeviceToHost));
  return out;
}

std::vector<float> GpuField::downloadPoints(std::size_t count) const {
  std::vector<float> out(3 * count);
  CUDA_CHECK(cudaStreamSynchronize(S(m_stream)));
  if (count)
    CUDA_CHECK(cudaMemcpy(out.data(), m_points, out.size() * sizeof(float), cudaMemcpyDeviceToHost));
  return out;
}

}  // namespace sph
