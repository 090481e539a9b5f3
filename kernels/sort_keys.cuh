// Launchers of stages 1-2 (paper 3.1-3.2): Z-order keys from the per-axis lookup tables in
// constant memory, CUB radix sort of (key, index) over the bits in use, and the gather of every
// particle array through the permutation (ping-pong buffers).
// Host-compilable: plain pointers and a stream; the kernels live in sort_keys.cu.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

#include "morton.cuh"

namespace sph {

// Device layout of one particle (see cuda_backend.cpp): pos = (x, y, z, mass),
// vel = (vx, vy, vz, kind as raw bits), rhop = (rho, p).
struct DeviceParticles {
  float4* pos;
  float4* vel;
  float2* rhop;
  uint32_t* id;
};

// Copies the lookup tables to __constant__ memory of the current device (once per device).
void uploadMortonTables(const MortonTables& tables);

// Number of key bits a sort must look at: bit length of the key of the domain's max corner
// (keys are monotone in every coordinate, so no particle inside the domain has a larger key).
int keyEndBit(const MortonTables& tables, const GridParams& grid, Vec3 domain_max);

// keys[i] = Z-order key of pos[i]; vals[i] = i.
void launchComputeKeys(const float4* pos, uint32_t* keys, uint32_t* vals, uint32_t n,
                       GridParams grid, cudaStream_t stream);

// CUB temporary storage for launchSortPairs with n items.
std::size_t sortTempBytes(uint32_t n, int end_bit);

// Stable LSD radix sort of (keys[sel], vals[sel]) on bits [0, end_bit) with cub::DoubleBuffer;
// on return *key_sel / *val_sel name the buffers holding the sorted keys / permutation.
void launchSortPairs(void* temp, std::size_t temp_bytes, uint32_t* keys[2], int* key_sel,
                     uint32_t* vals[2], int* val_sel, uint32_t n, int end_bit,
                     cudaStream_t stream);

// Orders each run of equal sorted keys by particle id (ids[perm[.]]), so that the order is a
// function of (key, id) alone, as in the CPU backend's sortOrder(keys, ids). Runs are a few
// particles (one grid cell); each run is insertion-sorted by the thread at its head.
void launchSortRunsById(const uint32_t* sorted_keys, uint32_t* perm, const uint32_t* ids,
                        uint32_t n, cudaStream_t stream);

// out.f[i] = in.f[perm[i]] for every array.
void launchGather(const DeviceParticles& in, const DeviceParticles& out, const uint32_t* perm,
                  uint32_t n, cudaStream_t stream);

}  // namespace sph
