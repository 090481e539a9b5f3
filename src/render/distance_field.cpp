// CPU partial distance field: the grid is cut into z-slabs, one per OpenMP thread, and every
// thread rasterises the part of each particle's box that falls in its slab, so no two threads
// write the same voxel and the min() needs no atomics.
#include "render/distance_field.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

namespace sph {

FieldGrid makeFieldGrid(const float lo[3], const float hi[3], const FieldSettings& s) {
  FieldGrid g{};
  float ext[3], longest = 0;
  for (int a = 0; a < 3; ++a) {
    ext[a] = std::max(hi[a] - lo[a], 1e-6f);
    longest = std::max(longest, ext[a]);
  }
  for (int a = 0; a < 3; ++a) {
    if (s.domain_bounds) {
      const float v = longest / float(s.resolution);
      g.dims[a] = std::max(1, int(std::ceil(ext[a] / v - 1e-4f)));
      g.voxel[a] = v;
    } else {
      g.dims[a] = s.resolution;
      g.voxel[a] = ext[a] / float(s.resolution);
    }
    g.inv_voxel[a] = 1.0f / g.voxel[a];
    g.origin[a] = lo[a];
  }
  g.r = s.r;
  g.r_max = s.r * std::sqrt(3.0f);
  g.r_min = std::min(s.r_min, g.r_max);
  g.far_value = 2.0f * g.r_max;
  return g;
}

void surfaceBounds(const float* x, const float* y, const float* z, const uint32_t* idx,
                   std::size_t n, float r, float lo[3], float hi[3]) {
  for (int a = 0; a < 3; ++a) lo[a] = hi[a] = 0.0f;
  if (n == 0) return;
  float mn[3] = {INFINITY, INFINITY, INFINITY}, mx[3] = {-INFINITY, -INFINITY, -INFINITY};
  const float* p[3] = {x, y, z};
  for (std::size_t k = 0; k < n; ++k)
    for (int a = 0; a < 3; ++a) {
      mn[a] = std::min(mn[a], p[a][idx[k]]);
      mx[a] = std::max(mx[a], p[a][idx[k]]);
    }
  const float margin = 2.0f * r;
  for (int a = 0; a < 3; ++a) lo[a] = mn[a] - margin, hi[a] = mx[a] + margin;
}

std::vector<float> computeDistanceField(const FieldGrid& g, const float* x, const float* y,
                                        const float* z, const uint32_t* idx, std::size_t n) {
  const long long total = (long long)g.dims[0] * g.dims[1] * g.dims[2];
  std::vector<float> f(std::size_t(total), g.far_value);
#pragma omp parallel
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const int k_begin = int((long long)g.dims[2] * t / nt);
    const int k_end = int((long long)g.dims[2] * (t + 1) / nt);
    for (std::size_t q = 0; q < n; ++q) {
      const uint32_t p = idx[q];
      int lo[3], hi[3];
      boxRange(g, 2, z[p], lo[2], hi[2]);
      const int kb = std::max(lo[2], k_begin), ke = std::min(hi[2], k_end - 1);
      if (kb > ke) continue;
      boxRange(g, 0, x[p], lo[0], hi[0]);
      boxRange(g, 1, y[p], lo[1], hi[1]);
      for (int k = kb; k <= ke; ++k)
        for (int j = lo[1]; j <= hi[1]; ++j)
          for (int i = lo[0]; i <= hi[0]; ++i) {
            const float v = bandValue(g, voxelDistance(g, i, j, k, x[p], y[p], z[p]));
            if (v < 0.0f) continue;
            float& o = f[std::size_t(fieldIndex(g, i, j, k))];
            o = std::min(o, v);
          }
    }
  }
  return f;
}

}  // namespace sph
