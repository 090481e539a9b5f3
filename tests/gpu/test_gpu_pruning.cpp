// The pair passes' candidate filter (BackendOptions::prune_candidates, neighbour_staging.cuh):
// a piece stages only the particles of its 27 blocks within R of its self particles' box. It
// drops only candidates that no pair term takes and keeps the others in their order, so a run
// must be bitwise the run that stages every candidate, in every pass the scenes below enable
// (summed and continuity densities with diffusion, wall pressure, forces with viscosity and
// shifting, PCISPH's passes, surface flags), and it must stage fewer candidates than the 27
// blocks hold. Skipped without a GPU (SPH_REQUIRE_GPU=1: fails instead).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

#include "need_gpu.h"

namespace sph {
namespace {

std::unique_ptr<Backend> gpuBackend(bool prune, int n_max, int tpp) {
  BackendOptions opt;
  opt.max_block_particles = n_max;
  opt.threads_per_particle = tpp;
  opt.prune_candidates = prune;
  std::string why;
  auto b = makeCudaBackend(opt, &why);
  if (!b) throw std::runtime_error("makeCudaBackend: " + why);
  return b;
}

SceneConfig damBreak(std::vector<std::string> extra) {
  std::vector<std::string> sets{"particles.spacing=0.03", "output.interval=0"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml", sets);
}

struct Outcome {
  ParticleStore s;
  std::vector<uint32_t> surface;
  NeighbourStats stats;
};

Outcome runSteps(const SceneConfig& cfg, bool prune, int n_max, int tpp, int steps) {
  Simulation sim(buildScene(cfg), gpuBackend(prune, n_max, tpp), n_max);
  sim.initialise();
  for (int k = 0; k < steps; ++k) sim.step();
  Outcome o;
  Backend& b = sim.backend();
  b.download(o.s);
  o.surface = b.surfaceParticles();
  b.buildNeighbours();
  o.stats = b.neighbourStats();
  return o;
}

void expectBitwise(const ParticleStore& a, const ParticleStore& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.vx, b.vx);
  EXPECT_EQ(a.vy, b.vy);
  EXPECT_EQ(a.vz, b.vz);
  EXPECT_EQ(a.rho, b.rho);
  EXPECT_EQ(a.p, b.p);
}

struct Variant {
  const char* name;
  std::vector<std::string> sets;
};

TEST(GpuPruning, RunsBitwiseEqualToStagingEveryCandidate) {
  SPH_NEED_GPU();
  const std::vector<Variant> variants = {
      {"summation + viscosity (the default)", {}},
      {"continuity + Fourtakas diffusion",
       {"sph.density=\"continuity\"", "sph.density_diffusion=\"fourtakas\""}},
      {"Wendland, shifting, extrapolated walls",
       {"sph.kernel=\"wendland_c2\"", "sph.h_factor=2.0", "sph.shifting=\"fickian\"",
        "sph.wall_density=\"extrapolated\""}},
      {"PCISPH", {"solver.method=\"pcisph\""}},
  };
  for (const Variant& v : variants) {
    const SceneConfig cfg = damBreak(v.sets);
    for (const auto& [n_max, tpp] : {std::pair{16, 2}, std::pair{64, 1}, std::pair{32, 4}}) {
      SCOPED_TRACE(std::string(v.name) + ", N = " + std::to_string(n_max) +
                   ", tpp = " + std::to_string(tpp));
      const Outcome on = runSteps(cfg, true, n_max, tpp, 40);
      const Outcome off = runSteps(cfg, false, n_max, tpp, 40);
      expectBitwise(on.s, off.s);
      EXPECT_EQ(on.surface, off.surface);
      // The 27 blocks' candidates do not depend on the filter; the staged ones do.
      EXPECT_DOUBLE_EQ(on.stats.mean_candidates, off.stats.mean_candidates);
      EXPECT_DOUBLE_EQ(on.stats.mean_neighbours, off.stats.mean_neighbours);
      EXPECT_DOUBLE_EQ(off.stats.mean_staged, off.stats.mean_candidates);
      EXPECT_LT(on.stats.mean_staged, 0.95 * on.stats.mean_candidates);
      EXPECT_GT(on.stats.mean_staged, on.stats.mean_neighbours);
      std::printf("[ pruning  ] %s, N = %d, tpp = %d: %.1f neighbours, %.1f candidates, %.1f "
                  "staged\n",
                  v.name, n_max, tpp, on.stats.mean_neighbours, on.stats.mean_candidates,
                  on.stats.mean_staged);
    }
  }
}

}  // namespace
}  // namespace sph
