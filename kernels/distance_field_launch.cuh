// Launchers of the CUDA partial distance field (paper 4.2) and of the renderer's small helpers
// (bounds of the surface particles, occupancy of all fluid particles, surface positions for the
// bounds geometry). Per-voxel math: distance_field.cuh.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

#include "distance_field.cuh"

namespace sph {

// field[v] = far_value for every voxel.
void launchFieldFill(float* field, std::size_t voxels, float value, cudaStream_t stream);
// Rasterises the box of every surface particle pos[idx[k]] (atomic min on the float bits:
// distances are >= 0, so their bit patterns order like the values).
void launchFieldRasterise(const FieldGrid& g, const float4* pos, const uint32_t* idx,
                          std::size_t count, float* field, cudaStream_t stream);
// lo_hi[0..2] = min, lo_hi[3..5] = max of the surface positions (ordered-int atomics; the
// buffer is reset inside).
void launchSurfaceBounds(const float4* pos, const uint32_t* idx, std::size_t count, int* lo_hi,
                         cudaStream_t stream);
// occ[cell] = 1 where a fluid particle (vel.w kind bits == fluid) lies; occ is zeroed inside.
void launchOccupancy(const float4* pos, const float4* vel, std::size_t n, const float origin[3],
                     const float cell[3], const int dims[3], uint8_t* occ, cudaStream_t stream);
// xyz[3k..3k+2] = pos[idx[k]].xyz (the point buffer of the bounds pass).
void launchGatherPoints(const float4* pos, const uint32_t* idx, std::size_t count, float* xyz,
                        cudaStream_t stream);

}  // namespace sph
