// Open scenes on the CUDA backend against the CPU reference (issue 16): the one-rank staged
// redistribution with outflow (exact: integer functions of the same float positions), a short
// water jet with outflow (the counts exactly, positions within the bound of
// GpuBackend.DamBreak200StepsMatchesCpu), and the device capacity growing geometrically while
// the surface extraction follows the growing count. Skipped without a GPU (SPH_REQUIRE_GPU=1:
// fails instead).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <string>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

#include "need_gpu.h"

namespace sph {
namespace {

std::unique_ptr<Backend> gpuBackend(bool debug = true) {
  BackendOptions opt;
  opt.max_block_particles = 16;
  opt.gpu_debug = debug;
  std::string why;
  auto b = makeCudaBackend(opt, &why);
  if (!b) throw std::runtime_error("makeCudaBackend: " + why);
  return b;
}

std::unique_ptr<Backend> cpuBackend() {
  BackendOptions opt;
  opt.max_block_particles = 16;
  return makeCpuBackend(opt);
}

// configs/water_jet.toml, coarse, with a second nozzle just inside the +x face of the domain:
// its particles leave within ~50 steps (domain.outflow = "remove").
SceneConfig coarseJet(std::vector<std::string> extra = {}) {
  std::vector<std::string> sets{"particles.spacing=0.025", "output.interval=0",
                                "emitter[1].position=[0.58,0.25,0.9]",
                                "emitter[1].direction=[1,0,0]", "emitter[1].radius=0.02",
                                "emitter[1].speed=2"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return loadScene(std::string(SPH_SOURCE_DIR) + "/configs/water_jet.toml", sets);
}

TEST(GpuJet, StagedSortWithOutflowEqualsCpu) {
  SPH_NEED_GPU();
  const SceneConfig cfg = loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml",
                                    {"particles.spacing=0.05", "domain.outflow=\"remove\""});
  Scene scene = buildScene(cfg);
  computeBoundaryMasses(scene.particles, scene.phys, cfg.rest_density);
  ParticleStore s = scene.particles;
  std::vector<uint32_t> perm(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) perm[i] = uint32_t((i * 7919) % s.size());
  s.permute(perm);
  std::size_t moved = 0;
  for (std::size_t i = 0; i < s.size() && moved < 5; ++i)
    if (s.kind[i] == kFluid && i % 7 == 0) {
      s.x[i] = float(cfg.domain.min[0]) - 0.01f * float(++moved);
    }
  auto c = cpuBackend();
  auto g = gpuBackend();
  Domain dc(MPI_COMM_NULL), dg(MPI_COMM_NULL);
  for (Domain* d : {&dc, &dg}) d->setOpen(true);
  Domain::Arrivals arr;
  ParticleRecord r = s.record(0);
  r.kind = kFluid;
  r.id = 5000000;
  r.z += 0.003f;
  arr.records.push_back(r);
  for (auto* b : {c.get(), g.get()}) {
    b->setParams(scene.phys, scene.surf);
    b->upload(s);
  }
  dc.redistribute(*c, 1e9, 0, &arr);
  dg.redistribute(*g, 1e9, 0, &arr);
  EXPECT_EQ(dc.removedLocal(), 5u);
  EXPECT_EQ(dg.removedLocal(), 5u);
  EXPECT_EQ(c->ownedCount(), g->ownedCount());
  ParticleStore a, b;
  c->download(a);
  g->download(b);
  ASSERT_EQ(a.size(), s.size() - 5 + 1);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const ParticleRecord ra = a.record(i), rb = b.record(i);
    ASSERT_EQ(std::memcmp(&ra, &rb, sizeof ra), 0) << "particle " << i << " (id " << ra.id << ")";
  }
  const BlockList lc = c->blockList(), lg = g->blockList();
  EXPECT_EQ(lc.keys, lg.keys);
  EXPECT_EQ(lc.block_keys, lg.block_keys);
  EXPECT_EQ(lc.block_start, lg.block_start);
  EXPECT_EQ(lc.piece_start, lg.piece_start);
  EXPECT_EQ(lc.piece_count, lg.piece_count);
  EXPECT_EQ(lc.piece_block, lg.piece_block);
}

TEST(GpuJet, JetWithOutflowMatchesCpu) {
  SPH_NEED_GPU();
  const SceneConfig cfg = coarseJet();
  Simulation sc(buildScene(cfg), cpuBackend());
  Simulation sg(buildScene(cfg), gpuBackend());
  for (int s = 0; s < 300; ++s) {
    sc.step();
    sg.step();
  }
  EXPECT_NEAR(sc.time(), sg.time(), 1e-3 * sc.time());
  EXPECT_EQ(sc.emittedCount(), sg.emittedCount());
  EXPECT_EQ(sc.removedCount(), sg.removedCount());
  EXPECT_GT(sc.removedCount(), 0u) << "the second nozzle's particles left the domain";
  EXPECT_EQ(sc.particleCount(), sg.particleCount());
  const ParticleStore a = sc.snapshot(), b = sg.snapshot();
  ASSERT_EQ(a.size(), b.size());
  std::map<uint32_t, std::size_t> where;
  for (std::size_t i = 0; i < b.size(); ++i) where[b.id[i]] = i;
  const double extent = std::max({cfg.domain.max[0] - cfg.domain.min[0],
                                  cfg.domain.max[1] - cfg.domain.min[1],
                                  cfg.domain.max[2] - cfg.domain.min[2]});
  double dx = 0, fall = 0;
  std::size_t fluid = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    auto it = where.find(a.id[i]);
    ASSERT_NE(it, where.end()) << "id " << a.id[i] << " only on the CPU";
    const std::size_t j = it->second;
    dx = std::max({dx, std::abs(double(a.x[i]) - b.x[j]), std::abs(double(a.y[i]) - b.y[j]),
                   std::abs(double(a.z[i]) - b.z[j])});
    if (a.kind[i] == kFluid) ++fluid, fall = std::max(fall, 0.9 - double(a.z[i]));
  }
  std::printf("    jet, 300 steps (t = %.4f s): %zu fluid, %llu emitted, %llu removed; max |dx| "
              "CPU vs GPU = %.3g m (bound %.3g m), deepest fall %.3g m\n",
              sc.time(), fluid, (unsigned long long)sc.emittedCount(),
              (unsigned long long)sc.removedCount(), dx, 1e-3 * extent, fall);
  EXPECT_LE(dx, 1e-3 * extent);
  EXPECT_GT(fall, 10 * dx) << "the jet must have fallen far more than the backends differ";
}

TEST(GpuJet, CapacityGrowsGeometricallyAndTheSurfaceFollows) {
  SPH_NEED_GPU();
  // A jet into an almost empty domain (a small obstacle's 98 wall particles): the count grows by
  // the nozzle's 76 points every ~40 steps, from 98 to over 1,000; what falls out at the bottom is
  // removed.
  const SceneConfig cfg = parseScene(R"(
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.4, 1.0]
outflow = "remove"
[particles]
spacing = 0.02
[[obstacle]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
[[emitter]]
position = [0.2, 0.2, 0.95]
direction = [0, 0, -1]
radius = 0.1
speed = 3.0
[output]
interval = 0
)",
                                     "capacity.toml");
  Simulation sg(buildScene(cfg), gpuBackend(false));
  sg.initialise();
  const std::size_t n0 = std::size_t(sg.particleCount());
  std::set<std::size_t> sizes{sg.backend().memoryBytes()};
  for (int s = 0; s < 700; ++s) {
    sg.step();
    sizes.insert(sg.backend().memoryBytes());
  }
  const std::size_t n1 = std::size_t(sg.particleCount());
  ASSERT_GT(n1, n0 + 1000) << "the jet added particles";
  // 1.5x growth: about log(n1 / n0) / log(1.5) reallocations (and the first distribution buffers).
  const double growths = std::log(double(n1) / double(n0)) / std::log(1.5);
  std::printf("    capacity: %zu -> %zu particles in 700 steps, %zu distinct device sizes "
              "(geometric: ~%.1f growths)\n",
              n0, n1, sizes.size(), growths);
  EXPECT_LE(double(sizes.size()), growths + 4);
  // The surface of the grown state: the GPU's extraction equals the CPU's on the same particles.
  ParticleStore s = sg.snapshot();
  const Scene scene = buildScene(cfg);
  auto c = cpuBackend();
  auto g = gpuBackend();
  for (auto* b : {c.get(), g.get()}) {
    b->setParams(scene.phys, scene.surf);
    b->upload(s);
    b->buildNeighbours();
  }
  const auto sc = c->surfaceParticles(), sgs = g->surfaceParticles();
  EXPECT_GT(sc.size(), 0u);
  std::size_t differ = 0;
  for (std::size_t k = 0, m = 0; k < sc.size() || m < sgs.size();) {
    if (k < sc.size() && m < sgs.size() && sc[k] == sgs[m]) ++k, ++m;
    else if (m >= sgs.size() || (k < sc.size() && sc[k] < sgs[m])) ++k, ++differ;
    else ++m, ++differ;
  }
  EXPECT_LE(differ, 2u) << "surface particles of the grown state (borderline to rounding only)";
  Backend::DeviceSurface view;
  ASSERT_TRUE(g->deviceSurface(view));
  EXPECT_EQ(view.n, s.size());
  EXPECT_EQ(view.count, sgs.size());
}

}  // namespace
}  // namespace sph
