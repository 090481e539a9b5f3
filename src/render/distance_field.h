// The partial distance field on the host (paper 4.2): grid placement and the CPU rasteriser.
// The per-voxel rule is in kernels/distance_field.cuh, shared with the CUDA field.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "distance_field.cuh"

namespace sph {

struct FieldSettings {
  int resolution = 128;   // voxels along each axis (fluid bounds) or the longest axis (domain)
  bool domain_bounds = false;  // grid over the domain instead of the surface particles' box
  float r = 0.04f;        // box half-width around a surface particle (m)
  float r_min = 0.0f;     // inner edge of the band (m), from the transfer function
};

// Grid over [lo, hi]: with fluid bounds resolution^3 voxels (per-axis voxel size), with domain
// bounds cubic voxels and `resolution` of them along the longest axis.
FieldGrid makeFieldGrid(const float lo[3], const float hi[3], const FieldSettings& s);

// Box of the surface particles grown by r_max plus one voxel's worth of margin (2 r), so every
// written voxel lies inside; lo = hi = 0 when there are none.
void surfaceBounds(const float* x, const float* y, const float* z, const uint32_t* idx,
                   std::size_t n, float r, float lo[3], float hi[3]);

// The field for the surface particles idx[0..n) (positions by sorted index), x fastest.
std::vector<float> computeDistanceField(const FieldGrid& g, const float* x, const float* y,
                                        const float* z, const uint32_t* idx, std::size_t n);

}  // namespace sph
