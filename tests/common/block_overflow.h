// A block holding many more particles than N (sph.max_block_particles): the dense clump a fast
// impact or a collapsing corner produces. Blocks are split into pieces of at most N particles
// and every piece walks all 27 neighbour blocks in rounds, so no neighbour may be dropped: the
// backend's density must equal the brute-force sum of m_j W(r_ij) over every particle.
// Shared by the CPU unit test and the GPU test (tests/gpu), which run it on their backend.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "backend/backend.h"
#include "core/scene.h"
#include "morton.cuh"
#include "smoothing.cuh"

namespace sph::test_support {

// Cubic-spline parameters for particles in [lo, hi] with smoothing length h (neighbour tests).
inline PhysicsParams boxTestParams(double h, Vec3d lo, Vec3d hi) {
  PhysicsParams P{};
  P.h = float(h);
  P.support2 = float(4 * h * h);
  P.eos = TaitEos::make(1000.0f, 20.0f, 7, true);
  P.c0 = 20.0f;
  P.kernel = KernelType::kCubicSpline;
  P.domain_min = Vec3{float(lo[0]), float(lo[1]), float(lo[2])};
  P.domain_max = Vec3{float(hi[0]), float(hi[1]), float(hi[2])};
  P.density_max = 1e30f;
  P.grid = makeGrid(lo, hi, 2 * h);
  return P;
}

// `clump` particles inside a cube of side 0.4 h (one block: blocks are >= 2h wide, and a clump
// that straddles a block edge still puts > clump/8 in one) plus `background` random particles.
inline ParticleStore overflowScene(std::size_t clump, std::size_t background, double h, Vec3d lo,
                                   Vec3d hi, unsigned seed) {
  ParticleStore s;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float c[3] = {float(lo[0] + 0.37 * (hi[0] - lo[0])), float(lo[1] + 0.41 * (hi[1] - lo[1])),
                      float(lo[2] + 0.43 * (hi[2] - lo[2]))};
  for (std::size_t k = 0; k < clump; ++k)
    s.push(c[0] + float(0.4 * h) * u(rng), c[1] + float(0.4 * h) * u(rng), c[2] + float(0.4 * h) * u(rng),
           0, 0, 0, 0.5f + u(rng), kFluid);
  for (std::size_t k = 0; k < background; ++k)
    s.push(float(lo[0] + (hi[0] - lo[0]) * u(rng)), float(lo[1] + (hi[1] - lo[1]) * u(rng)),
           float(lo[2] + (hi[2] - lo[2]) * u(rng)), 0, 0, 0, 0.5f + u(rng), kFluid);
  return s;
}

// Runs the density pass on `b` (max_block_particles N) and checks: the largest block holds far
// more than N particles, every piece holds <= N, and every density equals brute force.
inline void checkOverflowDensity(Backend& b, int N, std::size_t clump, double rel_tol) {
  const Vec3d lo{0, 0, 0}, hi{1, 1, 1};
  const double h = 0.05;
  const PhysicsParams P = boxTestParams(h, lo, hi);
  b.setParams(P, SurfaceParams{0.25f, 20});
  b.upload(overflowScene(clump, 4000, h, lo, hi, 1234u + unsigned(N)));
  b.buildNeighbours();
  b.computeDensity();
  ParticleStore s;
  b.download(s);
  const BlockList B = b.blockList();
  uint32_t biggest = 0;
  for (std::size_t k = 0; k + 1 < B.block_start.size(); ++k)
    biggest = std::max(biggest, B.block_start[k + 1] - B.block_start[k]);
  EXPECT_GT(biggest, uint32_t(20 * N)) << "the clump must overflow one block many times over";
  for (uint32_t c : B.piece_count) ASSERT_LE(c, uint32_t(N));
  const CubicSpline W = CubicSpline::make(float(h));
  double worst = 0;
  std::size_t worst_i = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    double sum = 0;
    for (std::size_t j = 0; j < s.size(); ++j) {
      const float dx = s.x[i] - s.x[j], dy = s.y[i] - s.y[j], dz = s.z[i] - s.z[j];
      const float r2 = dx * dx + dy * dy + dz * dz;
      if (r2 < P.support2) sum += double(s.mass[j]) * W.W(r2);
    }
    const double rel = std::abs(double(s.rho[i]) - sum) / sum;
    if (rel > worst) worst = rel, worst_i = i;
  }
  EXPECT_LT(worst, rel_tol) << "particle id " << s.id[worst_i] << ": backend density "
                            << s.rho[worst_i] << " (a dropped neighbour shows as a large error)";
  std::printf("N = %d: largest block %u particles (%.0f x N), %zu pieces, max relative density "
              "error vs brute force %.2e\n",
              N, biggest, double(biggest) / N, B.piece_count.size(), worst);
}

}  // namespace sph::test_support
