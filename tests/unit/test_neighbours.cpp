// Neighbour search through the block list against brute force (0, 1 and random particles), and
// the block list's structure: contiguous blocks, pieces of at most N covering every particle.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "backend/backend.h"
#include "core/scene.h"
#include "morton.cuh"

#include "../common/block_overflow.h"

using namespace sph;

namespace {

ParticleStore randomParticles(std::size_t n, Vec3d lo, Vec3d hi, unsigned seed) {
  ParticleStore s;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux{float(lo[0]), float(hi[0])},
      uy{float(lo[1]), float(hi[1])}, uz{float(lo[2]), float(hi[2])};
  for (std::size_t i = 0; i < n; ++i) s.push(ux(rng), uy(rng), uz(rng), 0, 0, 0, 1.0f, kFluid);
  return s;
}

// For every particle: the set of ids within R found through the block list.
std::vector<std::set<uint32_t>> viaBlocks(const ParticleStore& s, const BlockList& B,
                                          const PhysicsParams& P) {
  std::vector<std::set<uint32_t>> out(s.size());
  for (std::size_t pc = 0; pc < B.piece_start.size(); ++pc) {
    const uint32_t bk = B.block_keys[B.piece_block[pc]];
    for (uint32_t i = B.piece_start[pc]; i < B.piece_start[pc] + B.piece_count[pc]; ++i)
      for (int t = 0; t < 27; ++t) {
        uint32_t b, e;
        neighbourRange(B.block_keys.data(), B.block_start.data(), int(B.block_keys.size()), bk,
                       P.grid.block_shift, t, b, e);
        for (uint32_t j = b; j < e; ++j) {
          const float dx = s.x[i] - s.x[j], dy = s.y[i] - s.y[j], dz = s.z[i] - s.z[j];
          if (dx * dx + dy * dy + dz * dz < P.support2) out[s.id[i]].insert(s.id[j]);
        }
      }
  }
  return out;
}

std::vector<std::set<uint32_t>> bruteForce(const ParticleStore& s, const PhysicsParams& P) {
  std::vector<std::set<uint32_t>> out(s.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = 0; j < s.size(); ++j) {
      const float dx = s.x[i] - s.x[j], dy = s.y[i] - s.y[j], dz = s.z[i] - s.z[j];
      if (dx * dx + dy * dy + dz * dz < P.support2) out[s.id[i]].insert(s.id[j]);
    }
  return out;
}

void checkStructure(const BlockList& B, std::size_t n, int N, int shift) {
  ASSERT_EQ(B.keys.size(), n);
  ASSERT_TRUE(std::is_sorted(B.keys.begin(), B.keys.end()));
  ASSERT_EQ(B.block_start.size(), B.block_keys.size() + 1);
  if (n == 0) return;
  ASSERT_EQ(B.block_start.front(), 0u);
  ASSERT_EQ(B.block_start.back(), n);
  for (std::size_t b = 0; b < B.block_keys.size(); ++b) {
    if (b > 0) {
      ASSERT_LT(B.block_keys[b - 1], B.block_keys[b]);
    }
    for (uint32_t i = B.block_start[b]; i < B.block_start[b + 1]; ++i)
      ASSERT_EQ(blockKeyOf(B.keys[i], shift), B.block_keys[b]) << "block not contiguous";
  }
  std::vector<int> covered(n, 0);
  for (std::size_t p = 0; p < B.piece_start.size(); ++p) {
    ASSERT_GE(B.piece_count[p], 1u);
    ASSERT_LE(B.piece_count[p], uint32_t(N));
    const uint32_t b = B.piece_block[p];
    ASSERT_GE(B.piece_start[p], B.block_start[b]);
    ASSERT_LE(B.piece_start[p] + B.piece_count[p], B.block_start[b + 1]);
    for (uint32_t i = 0; i < B.piece_count[p]; ++i) covered[B.piece_start[p] + i]++;
  }
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(covered[i], 1) << "particle " << i;
}

struct Case {
  std::size_t n;
  int N;
};

}  // namespace

TEST(Neighbours, EmptyStore) {
  const Vec3d lo{0, 0, 0}, hi{1, 1, 1};
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(test_support::boxTestParams(0.05, lo, hi), SurfaceParams{0.25f, 20});
  b->upload(ParticleStore{});
  b->buildNeighbours();
  b->computeDensity();
  const BlockList B = b->blockList();
  EXPECT_TRUE(B.block_keys.empty());
  EXPECT_TRUE(B.piece_start.empty());
  checkStructure(B, 0, 64, 0);
}

TEST(Neighbours, SingleParticleSeesItself) {
  const Vec3d lo{0, 0, 0}, hi{1, 1, 1};
  const auto P = test_support::boxTestParams(0.05, lo, hi);
  ParticleStore s;
  s.push(0.5f, 0.5f, 0.5f, 0, 0, 0, 1.0f, kFluid);
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(P, SurfaceParams{0.25f, 20});
  b->upload(s);
  b->buildNeighbours();
  const BlockList B = b->blockList();
  ASSERT_EQ(B.block_keys.size(), 1u);
  const auto nb = viaBlocks(s, B, P);
  EXPECT_EQ(nb[0], std::set<uint32_t>({0u}));
  b->computeDensity();
  ParticleStore d;
  b->download(d);
  EXPECT_FLOAT_EQ(d.rho[0], CubicSpline::make(0.05f).W(0.0f));
}

TEST(Neighbours, RandomParticlesMatchBruteForce) {
  const Vec3d lo{-0.3, 0.1, 0.0}, hi{0.9, 0.6, 0.45};
  for (const Case c : {Case{2, 64}, Case{300, 8}, Case{3000, 64}, Case{3000, 17}}) {
    for (double h : {0.01, 0.03, 0.08}) {
      const auto P = test_support::boxTestParams(h, lo, hi);
      ParticleStore s = randomParticles(c.n, lo, hi, unsigned(c.n * 31 + c.N));
      // Dense clump so blocks overflow N and get split into several pieces.
      for (int k = 0; k < 200; ++k)
        s.push(0.2f + 1e-4f * float(k % 7), 0.3f + 1e-4f * float(k % 5), 0.2f, 0, 0, 0, 1, kFluid);
      BackendOptions opt;
      opt.max_block_particles = c.N;
      auto b = makeCpuBackend(opt);
      b->setParams(P, SurfaceParams{0.25f, 20});
      b->upload(s);
      b->buildNeighbours();
      ParticleStore sorted;
      b->download(sorted);
      const BlockList B = b->blockList();
      checkStructure(B, sorted.size(), c.N, P.grid.block_shift);
      const auto got = viaBlocks(sorted, B, P);
      const auto want = bruteForce(sorted, P);
      for (std::size_t i = 0; i < want.size(); ++i)
        ASSERT_EQ(got[i], want[i]) << "particle id " << i << " n=" << c.n << " h=" << h;
    }
  }
}

TEST(Neighbours, SortIsStableAndKeysMatchPositions) {
  const Vec3d lo{0, 0, 0}, hi{1, 1, 1};
  const auto P = test_support::boxTestParams(0.02, lo, hi);
  ParticleStore s;
  // Many particles in one cell: equal keys must keep their input (id) order.
  for (int i = 0; i < 50; ++i) s.push(0.5f, 0.5f, 0.5f, 0, 0, 0, 1.0f, kFluid);
  for (int i = 0; i < 50; ++i) s.push(0.1f, 0.2f, 0.3f, 0, 0, 0, 1.0f, kFluid);
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(P, SurfaceParams{0.25f, 20});
  b->upload(s);
  b->buildNeighbours();
  ParticleStore d;
  b->download(d);
  MortonTables t;
  fillMortonTables(t);
  const BlockList B = b->blockList();
  for (std::size_t i = 0; i < d.size(); ++i)
    ASSERT_EQ(B.keys[i], particleKey(t, P.grid, Vec3{d.x[i], d.y[i], d.z[i]}));
  for (std::size_t i = 1; i < d.size(); ++i)
    if (B.keys[i] == B.keys[i - 1]) {
      ASSERT_LT(d.id[i - 1], d.id[i]);
    }
}
