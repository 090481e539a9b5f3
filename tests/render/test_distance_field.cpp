// The CPU partial distance field (paper 4.2) against brute force over every voxel and every
// particle: (1) exactly the box-and-band rule (min over the particles whose box holds the voxel
// centre and whose distance is <= r_max, d < r_min written as r_min; far elsewhere); (2) where
// the true nearest surface particle is within r (so its box holds the voxel) the field is that
// distance, clamped below at r_min; (3) beyond r_max of every particle the field is exactly the
// far value.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/distance_field.h"

using namespace sph;

namespace {

struct Cloud {
  std::vector<float> x, y, z;
  std::vector<uint32_t> idx;
};

Cloud randomCloud(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 0.3f);
  Cloud c;
  for (int i = 0; i < n; ++i) {
    c.x.push_back(u(rng));
    c.y.push_back(u(rng) * 0.5f);
    c.z.push_back(u(rng));
    if (i % 3 != 1) c.idx.push_back(uint32_t(i));  // not every particle is a surface particle
  }
  return c;
}

void checkField(const Cloud& c, const FieldSettings& fs) {
  float lo[3], hi[3];
  surfaceBounds(c.x.data(), c.y.data(), c.z.data(), c.idx.data(), c.idx.size(), fs.r, lo, hi);
  const FieldGrid g = makeFieldGrid(lo, hi, fs);
  const std::vector<float> f =
      computeDistanceField(g, c.x.data(), c.y.data(), c.z.data(), c.idx.data(), c.idx.size());
  long exact_near = 0, exact_far = 0, band = 0;
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j)
      for (int i = 0; i < g.dims[0]; ++i) {
        float rule = g.far_value;
        double nearest = INFINITY;
        const float cx = voxelCentre(g, 0, i), cy = voxelCentre(g, 1, j), cz = voxelCentre(g, 2, k);
        for (uint32_t p : c.idx) {
          const double dd = std::sqrt(double(cx - c.x[p]) * (cx - c.x[p]) +
                                      double(cy - c.y[p]) * (cy - c.y[p]) +
                                      double(cz - c.z[p]) * (cz - c.z[p]));
          nearest = std::min(nearest, dd);
          const bool in_box = cx >= c.x[p] - g.r && cx <= c.x[p] + g.r && cy >= c.y[p] - g.r &&
                              cy <= c.y[p] + g.r && cz >= c.z[p] - g.r && cz <= c.z[p] + g.r;
          if (!in_box) continue;
          const float d = voxelDistance(g, i, j, k, c.x[p], c.y[p], c.z[p]);
          if (d > g.r_max) continue;
          rule = std::min(rule, d < g.r_min ? g.r_min : d);
        }
        const float v = f[std::size_t(fieldIndex(g, i, j, k))];
        ASSERT_EQ(v, rule) << "voxel " << i << "," << j << "," << k;
        if (nearest < g.r * 0.999) {
          ASSERT_NEAR(v, std::max(nearest, double(g.r_min)), 1e-6) << i << "," << j << "," << k;
          ++exact_near;
        } else if (nearest > g.r_max * 1.001) {
          ASSERT_EQ(v, g.far_value);
          ++exact_far;
        } else {
          ASSERT_GE(v, float(nearest) * (1 - 1e-6f));
          ++band;
        }
      }
  EXPECT_GT(exact_near, 100);
  EXPECT_GT(exact_far, 100);
  std::printf("    %dx%dx%d voxels: %ld within r, %ld beyond r_max, %ld between\n", g.dims[0],
              g.dims[1], g.dims[2], exact_near, exact_far, band);
}

}  // namespace

TEST(DistanceField, EqualsBruteForceFluidBounds) {
  FieldSettings fs;
  fs.resolution = 40;
  fs.r = 0.03f;
  fs.r_min = 0.008f;
  checkField(randomCloud(150, 7), fs);
}

TEST(DistanceField, EqualsBruteForceDomainBounds) {
  FieldSettings fs;
  fs.resolution = 48;
  fs.domain_bounds = true;
  fs.r = 0.02f;
  fs.r_min = 0.0f;
  checkField(randomCloud(200, 11), fs);
}

TEST(DistanceField, EmptyAndOutside) {
  FieldSettings fs;
  fs.resolution = 16;
  fs.r = 0.05f;
  const float lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
  const FieldGrid g = makeFieldGrid(lo, hi, fs);
  const std::vector<float> x{5.0f}, y{5.0f}, z{5.0f};
  const std::vector<uint32_t> idx{0};
  for (float v : computeDistanceField(g, x.data(), y.data(), z.data(), idx.data(), 1))
    ASSERT_EQ(v, g.far_value);  // a particle far outside the grid writes nothing
  EXPECT_EQ(g.r_max, 0.05f * std::sqrt(3.0f));
  EXPECT_GT(g.far_value, g.r_max);
}
