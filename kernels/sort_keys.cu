// Stages 1-2 (paper 3.1-3.2): keys, radix sort of (key, index), gather through the permutation.
#include <cub/device/device_radix_sort.cuh>

#include "cuda_check.cuh"
#include "sort_keys.cuh"

namespace sph {

namespace {

// Per-axis spread tables (paper 3.1, Figure 3), ORed together per particle.
__constant__ MortonTables c_tables;

__global__ void computeKeysKernel(const float4* __restrict__ pos, uint32_t* __restrict__ keys,
                                  uint32_t* __restrict__ vals, uint32_t n, GridParams grid) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const float4 p = pos[i];
  keys[i] = particleKey(c_tables, grid, Vec3{p.x, p.y, p.z});
  vals[i] = i;
}

__global__ void gatherKernel(DeviceParticles in, DeviceParticles out,
                             const uint32_t* __restrict__ perm, uint32_t n) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const uint32_t j = perm[i];
  out.pos[i] = in.pos[j];
  out.vel[i] = in.vel[j];
  out.rhop[i] = in.rhop[j];
  out.id[i] = in.id[j];
}

__global__ void sortRunsByIdKernel(const uint32_t* __restrict__ keys, uint32_t* __restrict__ perm,
                                   const uint32_t* __restrict__ ids, uint32_t n) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i + 1 >= n) return;
  const uint32_t k = keys[i];
  if ((i > 0 && keys[i - 1] == k) || keys[i + 1] != k) return;  // not the head of a run of >= 2
  uint32_t e = i + 2;
  while (e < n && keys[e] == k) ++e;
  for (uint32_t a = i + 1; a < e; ++a) {
    const uint32_t p = perm[a], id = ids[p];
    uint32_t b = a;
    while (b > i && ids[perm[b - 1]] > id) {
      perm[b] = perm[b - 1];
      --b;
    }
    perm[b] = p;
  }
}

constexpr int kThreads = 256;
uint32_t gridFor(uint32_t n) { return (n + kThreads - 1) / kThreads; }

}  // namespace

void uploadMortonTables(const MortonTables& tables) {
  CUDA_CHECK(cudaMemcpyToSymbol(c_tables, &tables, sizeof(MortonTables)));
}

int keyEndBit(const MortonTables& tables, const GridParams& grid, Vec3 domain_max) {
  const uint32_t max_key = particleKey(tables, grid, domain_max);
  int bits = 0;
  while (bits < 32 && (max_key >> bits) != 0u) ++bits;
  return bits < 1 ? 1 : bits;
}

void launchComputeKeys(const float4* pos, uint32_t* keys, uint32_t* vals, uint32_t n,
                       GridParams grid, cudaStream_t stream) {
  if (n == 0) return;
  computeKeysKernel<<<gridFor(n), kThreads, 0, stream>>>(pos, keys, vals, n, grid);
  CUDA_CHECK_LAUNCH();
}

std::size_t sortTempBytes(uint32_t n, int end_bit) {
  std::size_t bytes = 0;
  cub::DoubleBuffer<uint32_t> k(nullptr, nullptr), v(nullptr, nullptr);
  CUDA_CHECK(cub::DeviceRadixSort::SortPairs(nullptr, bytes, k, v, n, 0, end_bit));
  return bytes;
}

void launchSortPairs(void* temp, std::size_t temp_bytes, uint32_t* keys[2], int* key_sel,
                     uint32_t* vals[2], int* val_sel, uint32_t n, int end_bit,
                     cudaStream_t stream) {
  if (n == 0) return;
  cub::DoubleBuffer<uint32_t> k(keys[*key_sel], keys[1 - *key_sel]);
  cub::DoubleBuffer<uint32_t> v(vals[*val_sel], vals[1 - *val_sel]);
  CUDA_CHECK(cub::DeviceRadixSort::SortPairs(temp, temp_bytes, k, v, n, 0, end_bit, stream));
  // DoubleBuffer flips its selector per pass; map it back onto our two buffers.
  *key_sel = (k.Current() == keys[0]) ? 0 : 1;
  *val_sel = (v.Current() == vals[0]) ? 0 : 1;
}

void launchSortRunsById(const uint32_t* sorted_keys, uint32_t* perm, const uint32_t* ids,
                        uint32_t n, cudaStream_t stream) {
  if (n < 2) return;
  sortRunsByIdKernel<<<gridFor(n), kThreads, 0, stream>>>(sorted_keys, perm, ids, n);
  CUDA_CHECK_LAUNCH();
}

void launchGather(const DeviceParticles& in, const DeviceParticles& out, const uint32_t* perm,
                  uint32_t n, cudaStream_t stream) {
  if (n == 0) return;
  gatherKernel<<<gridFor(n), kThreads, 0, stream>>>(in, out, perm, n);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
