// CUDA partial distance field: one warp per surface particle, its lanes striding over the
// voxels of the particle's box; min() through atomicMin on the float bit patterns (all values
// are non-negative). Compiled with -fmad=false so that the distances round exactly like the CPU
// field's (kernels/distance_field.cuh).
#include "cuda_check.cuh"
#include "distance_field_launch.cuh"

namespace sph {

namespace {

__global__ void fillKernel(float* f, std::size_t n, float v) {
  const std::size_t i = std::size_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < n) f[i] = v;
}

__global__ void rasteriseKernel(FieldGrid g, const float4* __restrict__ pos,
                                const uint32_t* __restrict__ idx, std::size_t count,
                                float* __restrict__ field) {
  const std::size_t q = (std::size_t(blockIdx.x) * blockDim.x + threadIdx.x) / 32;
  const int lane = threadIdx.x & 31;
  if (q >= count) return;
  const float4 p = pos[idx[q]];
  int lo[3], hi[3];
  boxRange(g, 0, p.x, lo[0], hi[0]);
  boxRange(g, 1, p.y, lo[1], hi[1]);
  boxRange(g, 2, p.z, lo[2], hi[2]);
  const int nx = hi[0] - lo[0] + 1, ny = hi[1] - lo[1] + 1, nz = hi[2] - lo[2] + 1;
  if (nx <= 0 || ny <= 0 || nz <= 0) return;
  const int total = nx * ny * nz;
  for (int v = lane; v < total; v += 32) {
    const int i = lo[0] + v % nx, j = lo[1] + (v / nx) % ny, k = lo[2] + v / (nx * ny);
    const float val = bandValue(g, voxelDistance(g, i, j, k, p.x, p.y, p.z));
    if (val < 0.0f) continue;
    atomicMin(reinterpret_cast<int*>(field + fieldIndex(g, i, j, k)), __float_as_int(val));
  }
}

// Float -> int mapping that keeps the order of all finite floats.
__device__ int orderedInt(float f) {
  const int i = __float_as_int(f);
  return i >= 0 ? i : i ^ 0x7FFFFFFF;
}

__global__ void boundsInitKernel(int* lo_hi) {
  if (threadIdx.x < 3) lo_hi[threadIdx.x] = 0x7FFFFFFF;
  else if (threadIdx.x < 6) lo_hi[threadIdx.x] = int(0x80000000);
}

__global__ void boundsKernel(const float4* __restrict__ pos, const uint32_t* __restrict__ idx,
                             std::size_t count, int* lo_hi) {
  __shared__ int s[6];
  if (threadIdx.x < 3) s[threadIdx.x] = 0x7FFFFFFF;
  else if (threadIdx.x < 6) s[threadIdx.x] = int(0x80000000);
  __syncthreads();
  const std::size_t k = std::size_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (k < count) {
    const float4 p = pos[idx[k]];
    atomicMin(&s[0], orderedInt(p.x));
    atomicMin(&s[1], orderedInt(p.y));
    atomicMin(&s[2], orderedInt(p.z));
    atomicMax(&s[3], orderedInt(p.x));
    atomicMax(&s[4], orderedInt(p.y));
    atomicMax(&s[5], orderedInt(p.z));
  }
  __syncthreads();
  if (threadIdx.x < 3) atomicMin(&lo_hi[threadIdx.x], s[threadIdx.x]);
  else if (threadIdx.x < 6) atomicMax(&lo_hi[threadIdx.x], s[threadIdx.x]);
}

struct OccGrid {
  float origin[3], inv_cell[3];
  int dims[3];
};

__global__ void occupancyKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                                std::size_t n, OccGrid g, uint8_t* __restrict__ occ) {
  const std::size_t i = std::size_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i >= n) return;
  if ((__float_as_uint(vel[i].w) & kKindMask) != kFluid || isGhost(__float_as_uint(vel[i].w)))
    return;
  const float4 p = pos[i];
  const float c[3] = {p.x, p.y, p.z};
  int ijk[3];
  for (int a = 0; a < 3; ++a) {
    const float t = (c[a] - g.origin[a]) * g.inv_cell[a];
    if (!(t >= 0.0f) || t >= float(g.dims[a])) return;
    ijk[a] = int(t);
  }
  occ[ijk[0] + std::size_t(g.dims[0]) * (ijk[1] + std::size_t(g.dims[1]) * ijk[2])] = 1;
}

__global__ void gatherPointsKernel(const float4* __restrict__ pos, const uint32_t* __restrict__ idx,
                                   std::size_t count, float* __restrict__ xyz) {
  const std::size_t k = std::size_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (k >= count) return;
  const float4 p = pos[idx[k]];
  xyz[3 * k] = p.x;
  xyz[3 * k + 1] = p.y;
  xyz[3 * k + 2] = p.z;
}

unsigned blocksFor(std::size_t n, unsigned threads) { return unsigned((n + threads - 1) / threads); }

}  // namespace

void launchFieldFill(float* field, std::size_t voxels, float value, cudaStream_t stream) {
  if (voxels == 0) return;
  fillKernel<<<blocksFor(voxels, 256), 256, 0, stream>>>(field, voxels, value);
  CUDA_CHECK_LAUNCH();
}

void launchFieldRasterise(const FieldGrid& g, const float4* pos, const uint32_t* idx,
                          std::size_t count, float* field, cudaStream_t stream) {
  if (count == 0) return;
  rasteriseKernel<<<blocksFor(count * 32, 256), 256, 0, stream>>>(g, pos, idx, count, field);
  CUDA_CHECK_LAUNCH();
}

void launchSurfaceBounds(const float4* pos, const uint32_t* idx, std::size_t count, int* lo_hi,
                         cudaStream_t stream) {
  boundsInitKernel<<<1, 32, 0, stream>>>(lo_hi);
  CUDA_CHECK_LAUNCH();
  if (count == 0) return;
  boundsKernel<<<blocksFor(count, 256), 256, 0, stream>>>(pos, idx, count, lo_hi);
  CUDA_CHECK_LAUNCH();
}

void launchOccupancy(const float4* pos, const float4* vel, std::size_t n, const float origin[3],
                     const float cell[3], const int dims[3], uint8_t* occ, cudaStream_t stream) {
  OccGrid g;
  for (int a = 0; a < 3; ++a) {
    g.origin[a] = origin[a];
    g.inv_cell[a] = 1.0f / cell[a];
    g.dims[a] = dims[a];
  }
  CUDA_CHECK(cudaMemsetAsync(occ, 0, std::size_t(dims[0]) * dims[1] * dims[2], stream));
  if (n == 0) return;
  occupancyKernel<<<blocksFor(n, 256), 256, 0, stream>>>(pos, vel, n, g, occ);
  CUDA_CHECK_LAUNCH();
}

void launchGatherPoints(const float4* pos, const uint32_t* idx, std::size_t count, float* xyz,
                        cudaStream_t stream) {
  if (count == 0) return;
  gatherPointsKernel<<<blocksFor(count, 256), 256, 0, stream>>>(pos, idx, count, xyz);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
