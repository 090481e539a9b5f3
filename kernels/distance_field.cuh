// Partial distance field (paper 4.2): a uniform grid initialised to a maximum; around every
// surface particle a box of half-width r is rasterised, each voxel taking min(d, old) where d is
// the distance from the voxel centre to the particle, but only inside the band [r_min, r_max]
// (r_max = r sqrt(3), the box's corner; d < r_min writes r_min). This header holds the per-voxel
// math used by both the CPU field (src/render/distance_field.cpp) and the CUDA kernel
// (kernels/distance_field.cu); the .cu file is compiled with -fmad=false so that both evaluate
// d with the same IEEE roundings and the two fields agree bit for bit.
#pragma once

#include "common.cuh"

namespace sph {

struct FieldGrid {
  float origin[3];     // lower corner of voxel (0, 0, 0) (m)
  float voxel[3];      // voxel edge per axis (m)
  float inv_voxel[3];  // 1 / voxel
  int dims[3];         // voxels per axis; x runs fastest in memory
  float r;             // half-width of the box around each surface particle (m)
  float r_min, r_max;  // band of distances written (m); r_max = r sqrt(3)
  float far_value;     // initial value: "no surface near" (m), > r_max
};

SPH_HD float voxelCentre(const FieldGrid& g, int axis, int i) {
  return g.origin[axis] + (float(i) + 0.5f) * g.voxel[axis];
}

// First and last voxel index along `axis` whose centre c satisfies p - r <= c <= p + r (float
// arithmetic), clipped to the grid; lo > hi when the box misses the grid on this axis.
SPH_HD void boxRange(const FieldGrid& g, int axis, float p, int& lo, int& hi) {
  const float a = (p - g.r - g.origin[axis]) * g.inv_voxel[axis] - 0.5f;
  const float b = (p + g.r - g.origin[axis]) * g.inv_voxel[axis] - 0.5f;
  // Guard against huge values before the float -> int conversion.
  const float n = float(g.dims[axis]);
  const float ac = a < -1.0f ? -1.0f : (a > n ? n : a);
  const float bc = b < -1.0f ? -1.0f : (b > n ? n : b);
  // One voxel of slack each side, then the centre test itself decides (so the rounding of a and
  // b can neither add nor drop a voxel).
  lo = int(ceilf(ac)) - 1;
  hi = int(floorf(bc)) + 1;
  if (lo < 0) lo = 0;
  if (hi > g.dims[axis] - 1) hi = g.dims[axis] - 1;
  const float lo_edge = p - g.r, hi_edge = p + g.r;
  while (lo <= hi && voxelCentre(g, axis, lo) < lo_edge) ++lo;
  while (hi >= lo && voxelCentre(g, axis, hi) > hi_edge) --hi;
}

SPH_HD float voxelDistance(const FieldGrid& g, int i, int j, int k, float px, float py, float pz) {
  const float dx = voxelCentre(g, 0, i) - px;
  const float dy = voxelCentre(g, 1, j) - py;
  const float dz = voxelCentre(g, 2, k) - pz;
  return SPH_SQRTF(dx * dx + dy * dy + dz * dz);
}

// The value a particle at distance d contributes, or a negative number when it writes nothing
// (beyond the band's outer edge r_max).
SPH_HD float bandValue(const FieldGrid& g, float d) {
  if (d > g.r_max) return -1.0f;
  return d < g.r_min ? g.r_min : d;
}

SPH_HD long long fieldIndex(const FieldGrid& g, int i, int j, int k) {
  return (long long)i + (long long)g.dims[0] * ((long long)j + (long long)g.dims[1] * k);
}

}  // namespace sph
