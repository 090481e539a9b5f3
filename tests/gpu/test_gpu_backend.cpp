// CUDA backend against the CPU reference (STYLE.md 10). Without a usable GPU every test skips,
// unless SPH_REQUIRE_GPU=1, in which case they fail.
//
// What must be equal, and why:
//  - keys, the sort permutation (ids in sorted order) and the whole BlockList: exactly; both
//    backends compute the same integer functions of the same float positions.
//  - densities (fluid, and the walls' Adami density) after one pass: within 1e-5 relative. Same neighbours in the same order, but
//    nvcc contracts a*b+c into FMA inside the shared kernel math (the host build does not), so
//    sums differ in the last bits.
//  - positions after 200 dam-break steps: max |dx| <= 1e-3 x domain extent (1.5 mm here). The
//    FMA roundings above feed back through pressure and dt every step; the measured drift is
//    printed and is far smaller (it is a bound, not an expectation).
//  - the continuity density (sph.density = "continuity", with and without density diffusion)
//    after one pass on random velocities and densities: within 1e-4 of the change plus 2.5e-4
//    kg/m^3 (four float roundings of rho ~ 1000); after 200 dam-break steps as the positions
//    above (DensityDiffusion*).
//  - surface particles: exactly (the GPU surface kernel accumulates with explicit
//    round-to-nearest operations in the CPU's order, so only a particle whose |x - x_cm|^2 lies
//    within an ulp of the threshold could differ; such particles are checked and at most 2 of
//    them are tolerated, see SurfaceMatchesCpu).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "pair_terms.cuh"
#include "solver/solver.h"

#include "need_gpu.h"

namespace sph {
namespace {

uint32_t floatBits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

std::unique_ptr<Backend> gpu(int n_max = 64, bool timing = false) {
  BackendOptions opt;
  opt.max_block_particles = n_max;
  opt.gpu_debug = true;  // synchronise and check after every launch
  opt.stage_timing = timing;
  std::string why;
  auto b = makeCudaBackend(opt, &why);
  if (!b) throw std::runtime_error("makeCudaBackend: " + why);
  return b;
}

std::unique_ptr<Backend> cpu(int n_max = 64) {
  BackendOptions opt;
  opt.max_block_particles = n_max;
  return makeCpuBackend(opt);
}

// Small dam break (~10k particles) from the paper's scene file.
Scene damBreak(const std::string& kernel = "cubic_spline", double h_factor = 1.2) {
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  SceneConfig cfg = loadScene(
      path, {"particles.spacing=0.04", "output.interval=0", "container.max=[0.8, 0.6, 0.85]",
             "domain.min=[-0.2, -0.2, -0.2]", "domain.max=[1.0, 0.8, 1.2]", "sph.kernel=\"" + kernel + "\"",
             "sph.h_factor=" + std::to_string(h_factor)});
  Scene sc = buildScene(cfg);
  computeBoundaryMasses(sc.particles, sc.phys, cfg.rest_density);
  return sc;
}

// Seeded random particles: a uniform cloud, plus a dense clump so that some blocks hold more
// than N particles and are split into several pieces.
struct RandomScene {
  ParticleStore s;
  PhysicsParams phys{};
  SurfaceParams surf{0.25f, 20};
};

RandomScene randomScene(std::size_t n, unsigned seed) {
  RandomScene r;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(0.0f, 1.0f), uy(0.0f, 0.5f), uz(0.0f, 0.7f);
  std::uniform_real_distribution<float> uv(-1.0f, 1.0f), um(0.5f, 1.5f), u01(0.0f, 1.0f);
  const double h = 0.02;
  const float m0 = 1000.0f * float(std::pow(0.8 * h, 3));
  for (std::size_t i = 0; i < n; ++i) {
    float x = ux(rng), y = uy(rng), z = uz(rng);
    if (i % 20 == 0) {  // clump of 0.02 m around (0.5, 0.25, 0.35)
      x = 0.5f + 0.02f * (u01(rng) - 0.5f);
      y = 0.25f + 0.02f * (u01(rng) - 0.5f);
      z = 0.35f + 0.02f * (u01(rng) - 0.5f);
    }
    const uint32_t kind = (i % 10 == 3) ? kBoundary : kFluid;
    r.s.push(x, y, z, uv(rng), uv(rng), uv(rng), m0 * um(rng), kind);
    r.s.rho.back() = 1000.0f * um(rng);
    r.s.p.back() = 10.0f * uv(rng);
  }
  PhysicsParams& P = r.phys;
  P.h = float(h);
  P.support2 = float(4 * h * h);
  P.c0 = 20.0f;
  P.eos = TaitEos::make(1000.0f, P.c0, 7, true);
  P.alpha = 0.02f;
  P.visc_eps = float(0.01 * h * h);
  P.gravity = Vec3{0, 0, -9.81f};
  P.domain_min = Vec3{-0.01f, -0.01f, -0.01f};
  P.domain_max = Vec3{1.01f, 0.51f, 0.71f};
  P.density_max = 1e9f;
  P.density_min = 0.0f;
  P.kernel = KernelType::kCubicSpline;
  P.grid = makeGrid({-0.01, -0.01, -0.01}, {1.01, 0.51, 0.71}, 2 * h);
  return r;
}

void expectSameBlocks(const BlockList& c, const BlockList& g) {
  EXPECT_EQ(c.keys, g.keys);
  EXPECT_EQ(c.block_keys, g.block_keys);
  EXPECT_EQ(c.block_start, g.block_start);
  EXPECT_EQ(c.piece_start, g.piece_start);
  EXPECT_EQ(c.piece_count, g.piece_count);
  EXPECT_EQ(c.piece_block, g.piece_block);
}

// Uploads the same store to both backends and builds the neighbour structure.
void buildBoth(Backend& c, Backend& g, const ParticleStore& s, const PhysicsParams& P,
               const SurfaceParams& S) {
  c.setParams(P, S);
  g.setParams(P, S);
  c.upload(s);
  g.upload(s);
  c.buildNeighbours();
  g.buildNeighbours();
}

TEST(GpuBackend, KeysSortAndBlocksMatchCpuOnRandomScene) {
  SPH_NEED_GPU();
  for (int n_max : {32, 64, 128}) {
    SCOPED_TRACE("N = " + std::to_string(n_max));
    RandomScene r = randomScene(40000, 1234u + unsigned(n_max));
    auto c = cpu(n_max);
    auto g = gpu(n_max);
    buildBoth(*c, *g, r.s, r.phys, r.surf);
    const BlockList bc = c->blockList(), bg = g->blockList();
    expectSameBlocks(bc, bg);
    // The clump must have produced split blocks (several pieces per block).
    EXPECT_GT(bc.piece_start.size(), bc.block_keys.size());
    ParticleStore sc, sg;
    c->download(sc);
    g->download(sg);
    EXPECT_EQ(sc.id, sg.id) << "sort permutation differs";
    EXPECT_EQ(sc.x, sg.x);
    EXPECT_EQ(sc.vz, sg.vz);
    EXPECT_EQ(sc.mass, sg.mass);
    EXPECT_EQ(sc.kind, sg.kind);
    EXPECT_EQ(sc.rho, sg.rho);
    EXPECT_EQ(sc.p, sg.p);
    // A second build on already sorted data (the steady state) must agree too.
    c->buildNeighbours();
    g->buildNeighbours();
    expectSameBlocks(c->blockList(), g->blockList());
  }
}

TEST(GpuBackend, BlocksMatchCpuOnDamBreak) {
  SPH_NEED_GPU();
  Scene sc = damBreak();
  auto c = cpu();
  auto g = gpu();
  buildBoth(*c, *g, sc.particles, sc.phys, sc.surf);
  expectSameBlocks(c->blockList(), g->blockList());
  ParticleStore a, b;
  c->download(a);
  g->download(b);
  EXPECT_EQ(a.id, b.id);
  const NeighbourStats nc = c->neighbourStats(), ng = g->neighbourStats();
  EXPECT_DOUBLE_EQ(nc.mean_neighbours, ng.mean_neighbours);
  EXPECT_DOUBLE_EQ(nc.mean_candidates, ng.mean_candidates);
}

TEST(GpuBackend, EmptyAndSingleParticle) {
  SPH_NEED_GPU();
  for (std::size_t n : {std::size_t(0), std::size_t(1)}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    RandomScene r = randomScene(n, 7u);
    auto c = cpu();
    auto g = gpu();
    buildBoth(*c, *g, r.s, r.phys, r.surf);
    expectSameBlocks(c->blockList(), g->blockList());
    c->computeDensity();
    g->computeDensity();
    c->computeForces();
    g->computeForces();
    EXPECT_EQ(c->integrate(1e-4f).flags, g->integrate(1e-4f).flags);
    EXPECT_EQ(c->surfaceParticles(), g->surfaceParticles());
    EXPECT_EQ(g->size(), n);
  }
}

void expectDensityClose(Backend& c, Backend& g, const PhysicsParams& P) {
  c.computeDensity();
  g.computeDensity();
  ParticleStore a, b;
  c.download(a);
  g.download(b);
  ASSERT_EQ(a.size(), b.size());
  double worst = 0, worst_p = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.id[i], b.id[i]);
    worst = std::max(worst, std::abs(double(a.rho[i]) - b.rho[i]) / std::abs(double(a.rho[i])));
    worst_p = std::max(worst_p, std::abs(double(a.p[i]) - b.p[i]) / (std::abs(a.p[i]) + P.eos.B));
  }
  int shown = 0;
  std::size_t bad[2] = {0, 0};
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double rel = std::abs(double(a.rho[i]) - b.rho[i]) / std::abs(double(a.rho[i]));
    if (rel <= 1e-5) continue;
    ++bad[a.kind[i] == kFluid ? 0 : 1];
    if (shown++ >= 6) continue;
    double bf = 0;
    int nbrs = 0;
    for (std::size_t j = 0; j < a.size(); ++j) {
      const float dx = a.x[i] - a.x[j], dy = a.y[i] - a.y[j], dz = a.z[i] - a.z[j];
      const float r2 = dx * dx + dy * dy + dz * dz;
      if (r2 >= P.support2) continue;
      ++nbrs;
      bf += P.kernel == KernelType::kWendlandC2 ? a.mass[j] * WendlandC2::make(P.h).W(r2)
                                                : a.mass[j] * CubicSpline::make(P.h).W(r2);
    }
    std::printf("    mismatch: sorted %zu id %u kind cpu %u gpu %u x=(%.5f %.5f %.5f) rho cpu %.7g "
                "gpu %.7g brute %.7g (%d within R) mass %.6g/%.6g\n",
                i, a.id[i], a.kind[i], b.kind[i], a.x[i], a.y[i], a.z[i], a.rho[i], b.rho[i], bf,
                nbrs, a.mass[i], b.mass[i]);
  }
  if (bad[0] + bad[1])
    std::printf("    mismatches: %zu fluid, %zu boundary of %zu\n", bad[0], bad[1], a.size());
  EXPECT_LE(worst, 1e-5) << "max relative density difference";
  EXPECT_LE(worst_p, 1e-4) << "max pressure difference relative to |p| + B";
  std::printf("    density: max relative |drho| = %.3g, max |dp| / (|p| + B) = %.3g\n", worst,
              worst_p);
}

TEST(GpuBackend, DensityMatchesCpu) {
  SPH_NEED_GPU();
  {
    SCOPED_TRACE("random scene");
    RandomScene r = randomScene(30000, 99u);
    auto c = cpu();
    auto g = gpu();
    buildBoth(*c, *g, r.s, r.phys, r.surf);
    expectDensityClose(*c, *g, r.phys);
  }
  for (const auto& [kernel, hf, n_max] :
       {std::tuple<std::string, double, int>{"cubic_spline", 1.2, 64},
        {"cubic_spline", 1.2, 32}, {"wendland_c2", 2.0, 64}, {"wendland_c2", 2.0, 128}}) {
    SCOPED_TRACE("dam break, " + kernel + ", N = " + std::to_string(n_max));
    Scene sc = damBreak(kernel, hf);
    auto c = cpu(n_max);
    auto g = gpu(n_max);
    buildBoth(*c, *g, sc.particles, sc.phys, sc.surf);
    expectSameBlocks(c->blockList(), g->blockList());
    expectDensityClose(*c, *g, sc.phys);
  }
}

// The distribution stages (backend.h) with three virtual ranks and this process as rank 1: both
// backends get the same inputs, so every count, list, record, the sorted result and the refresh
// words must be equal; unpacking the refresh words into the ghosts must land on them exactly.
TEST(GpuBackend, DistributionStagesMatchCpu) {
  SPH_NEED_GPU();
  RandomScene r = randomScene(20000, 7u);
  auto c = cpu(16);
  auto g = gpu(16);
  buildBoth(*c, *g, r.s, r.phys, r.surf);  // a sorted state with a block list
  c->computeDensity();
  g->computeDensity();
  // Splitters at the thirds of the sorted keys (ties by id as the decomposition does).
  const BlockList bl = c->blockList();
  ParticleStore sorted;
  c->download(sorted);
  const std::size_t n = sorted.size();
  std::vector<uint64_t> split = {0, 0, 0, uint64_t(1) << 62};
  split[1] = (uint64_t(bl.keys[n / 3]) << 32) | sorted.id[n / 3];
  split[2] = (uint64_t(bl.keys[2 * n / 3]) << 32) | sorted.id[2 * n / 3];
  // Move some particles so that migrants go both ways.
  for (std::size_t i = 0; i < n; i += 13) sorted.x[i] = 1.0f - sorted.x[i];
  c->upload(sorted);
  g->upload(sorted);
  const std::size_t nm = c->assignOwners(split, 1);
  ASSERT_EQ(g->assignOwners(split, 1), nm);
  ASSERT_GT(nm, 0u);
  const ParticleRecord* mc = c->packMigrants();
  const std::vector<ParticleRecord> mig(mc, mc + nm);
  const ParticleRecord* mg = g->packMigrants();
  for (std::size_t k = 0; k < nm; ++k)
    ASSERT_EQ(std::memcmp(&mig[k], &mg[k], sizeof(ParticleRecord)), 0) << "migrant " << k;
  for (const ParticleRecord& m : mig) ASSERT_NE(m.aux, 1u);
  // "Received": every other migrant comes back (any records do for the comparison).
  std::vector<ParticleRecord> back;
  for (std::size_t k = 0; k < nm; k += 2) back.push_back(mig[k]);
  c->appendOwned(back.data(), back.size());
  g->appendOwned(back.data(), back.size());
  ASSERT_EQ(c->ownedCount(), g->ownedCount());
  int lc, hc, lg, hg;
  const std::size_t nc = c->haloCandidates(&lc, &hc);
  ASSERT_EQ(g->haloCandidates(&lg, &hg), nc);
  ASSERT_GT(nc, 0u);
  EXPECT_EQ(lc, lg);
  EXPECT_EQ(hc, hg);
  EXPECT_EQ(lc, 0);
  EXPECT_EQ(hc, 2);
  std::vector<uint32_t> f0c, f0g, f2c, f2g;
  c->facingBlocks(0, f0c);
  g->facingBlocks(0, f0g);
  c->facingBlocks(2, f2c);
  g->facingBlocks(2, f2g);
  EXPECT_EQ(f0c, f0g);
  EXPECT_EQ(f2c, f2g);
  ASSERT_FALSE(f0c.empty());
  ASSERT_TRUE(std::is_sorted(f0c.begin(), f0c.end()));
  // As the "blocks rank 0 occupies facing rank 1", this rank's own facing blocks serve.
  c->clearExports();
  g->clearExports();
  const auto e0 = c->selectExports(f0c);
  ASSERT_EQ(g->selectExports(f0c), e0);
  const auto e2 = c->selectExports(f2c);
  ASSERT_EQ(g->selectExports(f2c), e2);
  const std::size_t ne = e0.first + e0.second + e2.first + e2.second;
  ASSERT_GT(ne, 0u);
  const ParticleRecord* xc = c->packExports();
  const std::vector<ParticleRecord> ex(xc, xc + ne);
  const ParticleRecord* xg = g->packExports();
  for (std::size_t k = 0; k < ne; ++k)
    ASSERT_EQ(std::memcmp(&ex[k], &xg[k], sizeof(ParticleRecord)), 0) << "export " << k;
  // The exports come back as ghosts (fluid first, then walls, as packed).
  const std::size_t nf = e0.first + e2.first, nw = e0.second + e2.second;
  std::vector<ParticleRecord> gh;
  for (std::size_t k = 0; k < ne; ++k) {
    ParticleRecord q = ex[k];
    q.id += 1000000;  // distinct ids: ghosts are other ranks' particles
    gh.push_back(q);
  }
  c->appendGhosts(gh.data(), nf, nw);
  g->appendGhosts(gh.data(), nf, nw);
  c->sortParticles();
  g->sortParticles();
  ParticleStore dc, dg;
  c->download(dc);
  g->download(dg);
  ASSERT_EQ(dc.size(), dg.size());
  ASSERT_EQ(dc.size(), c->ownedCount() + ne);
  for (std::size_t i = 0; i < dc.size(); ++i) {
    const ParticleRecord a = dc.record(i), b = dg.record(i);
    ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "sorted particle " << i;
  }
  expectSameBlocks(c->blockList(), g->blockList());
  // The same pieces are interior (Pieces::kInterior: no ghost reaches them) on both backends.
  EXPECT_EQ(c->numPieces(), g->numPieces());
  EXPECT_EQ(c->interiorPieces(), g->interiorPieces());
  EXPECT_GT(c->interiorPieces(), 0u);
  EXPECT_LT(c->interiorPieces() + c->exportingPieces(), c->numPieces());
  // Refresh: pack equal; unpack writes exactly the ghosts of that kind.
  for (HaloField f : {HaloField::kFluidRhoP, HaloField::kWallRhoP}) {
    std::size_t wc = 0, wg = 0;
    const uint32_t* pc = c->packRefresh(f, &wc);
    const std::vector<uint32_t> vc(pc, pc + wc);
    const uint32_t* pg = g->packRefresh(f, &wg);
    g->refreshPacked();
    ASSERT_EQ(wc, wg);
    ASSERT_EQ(std::memcmp(vc.data(), pg, wc * 4), 0);
    const std::size_t count = f == HaloField::kWallRhoP ? nw : nf;
    ASSERT_EQ(wc, 2 * count);
    std::vector<uint32_t> in(wc);
    for (std::size_t k = 0; k < count; ++k) {
      const float rho = 2000.0f + float(k), p = -float(k);
      std::memcpy(&in[2 * k], &rho, 4);
      std::memcpy(&in[2 * k + 1], &p, 4);
    }
    c->unpackRefresh(f, in.data(), in.size());
    g->unpackRefresh(f, in.data(), in.size());
    ParticleStore ac, ag;
    c->download(ac);
    g->download(ag);
    std::size_t hit = 0;
    for (std::size_t i = 0; i < ag.size(); ++i) {
      ASSERT_EQ(ac.rho[i], ag.rho[i]) << "index " << i;
      ASSERT_EQ(ac.p[i], ag.p[i]) << "index " << i;
      const bool mine = isGhost(ag.kind[i]) &&
                        ((baseKind(ag.kind[i]) == kFluid) == (f == HaloField::kFluidRhoP));
      hit += mine && ag.rho[i] >= 2000.0f;
    }
    EXPECT_EQ(hit, count);
  }
  EXPECT_THROW(g->unpackRefresh(HaloField::kFluidRhoP, nullptr, 1), std::logic_error);
  // Split passes (the overlap of src/dist/domain.h): the same pieces hold exports on both
  // backends, the exporting pieces alone give every export its value, and with the rest the
  // whole pass's result, in the solver's order (fluid split, then wall split).
  const std::size_t np = c->blockList().piece_start.size();
  EXPECT_EQ(c->exportingPieces(), g->exportingPieces());
  EXPECT_GT(c->exportingPieces(), 0u);
  EXPECT_LT(c->exportingPieces(), np);
  auto words = [](Backend& b, HaloField f) {
    std::size_t w = 0;
    const uint32_t* p = b.packRefresh(f, &w);
    b.refreshPacked();
    return std::vector<uint32_t>(p, p + w);
  };
  ParticleStore split_c, split_g;
  for (Backend* b : {c.get(), g.get()}) {
    b->computeFluidDensity(Pieces::kExporting);
    const auto fluid_early = words(*b, HaloField::kFluidRhoP);
    b->computeFluidDensity(Pieces::kRest);
    b->computeWallPressure(Pieces::kExporting);
    const auto wall_early = words(*b, HaloField::kWallRhoP);
    b->computeWallPressure(Pieces::kRest);
    ParticleStore split, whole;
    b->download(split);
    b->computeDensity();
    b->download(whole);
    EXPECT_EQ(fluid_early, words(*b, HaloField::kFluidRhoP)) << b->name();
    EXPECT_EQ(wall_early, words(*b, HaloField::kWallRhoP)) << b->name();
    ASSERT_EQ(split.size(), whole.size());
    for (std::size_t i = 0; i < split.size(); ++i) {
      ASSERT_EQ(floatBits(split.rho[i]), floatBits(whole.rho[i])) << b->name() << " index " << i;
      ASSERT_EQ(floatBits(split.p[i]), floatBits(whole.p[i])) << b->name() << " index " << i;
    }
    (b == c.get() ? split_c : split_g) = split;
  }
  // Across the backends the sums differ in their last bits (fused multiply-adds, the threads
  // sharing a particle): the bounds of DensityMatchesCpu.
  ASSERT_EQ(split_c.size(), split_g.size());
  for (std::size_t i = 0; i < split_c.size(); ++i) {
    ASSERT_EQ(split_c.id[i], split_g.id[i]);
    EXPECT_LE(std::abs(double(split_c.rho[i]) - split_g.rho[i]) / std::abs(double(split_c.rho[i])),
              1e-5) << "index " << i;
    EXPECT_LE(std::abs(double(split_c.p[i]) - split_g.p[i]) / (std::abs(split_c.p[i]) + r.phys.eos.B),
              1e-4) << "index " << i;
  }
}

TEST(GpuBackend, ForcesAndIntegrateMatchCpu) {
  SPH_NEED_GPU();
  Scene sc = damBreak();
  auto c = cpu();
  auto g = gpu();
  buildBoth(*c, *g, sc.particles, sc.phys, sc.surf);
  c->computeDensity();
  g->computeDensity();
  const StepStatus fc = c->computeForces(), fg = g->computeForces();
  EXPECT_NEAR(fc.max_speed, fg.max_speed, 1e-6);
  // max|a| is a net value of about g left after pair terms of order c0^2 / h cancel: compare
  // it on that scale (see the bound on dv below).
  EXPECT_NEAR(fg.max_accel, fc.max_accel, 1e-6 * double(sc.phys.c0) * sc.phys.c0 / sc.phys.h);
  const float dt = 1e-4f;
  EXPECT_EQ(c->integrate(dt).flags, 0u);
  EXPECT_EQ(g->integrate(dt).flags, 0u);
  ParticleStore a, b;
  c->download(a);
  g->download(b);
  double dv = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.id[i], b.id[i]);
    dv = std::max({dv, std::abs(double(a.vx[i]) - b.vx[i]), std::abs(double(a.vy[i]) - b.vy[i]),
                   std::abs(double(a.vz[i]) - b.vz[i])});
  }
  // The pair terms live on the acoustic scale c0^2 / h (hundreds of m/s^2 here) and cancel to
  // about g in the resting column, so FMA roundings are bounded relative to that scale, not to
  // the net max|a|: |da| <= 1e-6 c0^2 / h (measured on an H100: |dv| = 2.2e-7 m/s at dt = 1e-4,
  // i.e. |da| = 2.2e-3 m/s^2, 15x below the bound).
  const double bound = 1e-6 * double(sc.phys.c0) * sc.phys.c0 / sc.phys.h * dt;
  EXPECT_LE(dv, bound);
  std::printf("    forces: max |dv| = %.3g m/s (bound %.3g, dt max|a| = %.3g m/s)\n", dv, bound,
              dt * fc.max_accel);
}

// `steps` steps of base on the CPU and the CUDA backend side by side, compared by particle id:
// the largest position difference, fluid density difference and fall (z from the start), and
// the domain's extent; the two states are kept for further checks.
struct SideBySide {
  double time = 0, extent = 0, dx = 0, drho = 0, moved = 0;
  ParticleStore cpu, gpu;
};
SideBySide runSideBySide(const Scene& base, int steps) {
  Simulation sc(base, cpu(), 64);
  Simulation sg(base, gpu(), 64);
  sc.initialise();
  sg.initialise();
  for (int s = 0; s < steps; ++s) {
    sc.step();
    sg.step();
  }
  EXPECT_NEAR(sc.time(), sg.time(), 1e-3 * sc.time());
  SideBySide r;
  r.time = sc.time();
  r.cpu = sc.snapshot();
  r.gpu = sg.snapshot();
  const ParticleStore &a = r.cpu, &b = r.gpu;
  EXPECT_EQ(a.size(), b.size());
  if (a.size() != b.size()) return r;
  std::vector<std::size_t> where(a.size());
  for (std::size_t i = 0; i < b.size(); ++i) where[b.id[i]] = i;
  const auto& d = base.cfg.domain;
  r.extent = std::max({d.max[0] - d.min[0], d.max[1] - d.min[1], d.max[2] - d.min[2]});
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t j = where[a.id[i]];
    r.dx = std::max({r.dx, std::abs(double(a.x[i]) - b.x[j]), std::abs(double(a.y[i]) - b.y[j]),
                     std::abs(double(a.z[i]) - b.z[j])});
    if (a.kind[i] == kFluid) r.drho = std::max(r.drho, std::abs(double(a.rho[i]) - b.rho[j]));
    r.moved = std::max(r.moved, std::abs(double(a.z[i]) - base.particles.z[a.id[i]]));
  }
  return r;
}

TEST(GpuBackend, DamBreak200StepsMatchesCpu) {
  SPH_NEED_GPU();
  Scene base = damBreak();
  const SideBySide r = runSideBySide(base, 200);
  ASSERT_EQ(r.cpu.size(), r.gpu.size());
  const ParticleStore& a = r.cpu;
  const ParticleStore& b = r.gpu;
  const double dx = r.dx, moved = r.moved, extent = r.extent;
  std::printf("    200 steps (t = %.4f s, %zu particles): max |dx| CPU vs GPU = %.3g m, "
              "max fall = %.3g m, bound = %.3g m\n",
              r.time, a.size(), dx, moved, 1e-3 * extent);
  EXPECT_LE(dx, 1e-3 * extent);
  EXPECT_GT(moved, 10 * dx) << "the column must have moved far more than the backends differ";

  // Surface particles of the GPU's state, found by both backends on identical input.
  auto c = cpu();
  auto g = gpu();
  buildBoth(*c, *g, b, base.phys, base.surf);
  const auto s_cpu = c->surfaceParticles(), s_gpu = g->surfaceParticles();
  EXPECT_GT(s_cpu.size(), 0u);
  EXPECT_EQ(s_cpu, s_gpu);
}

// Brute-force |x_i - x_cm|^2 / (thr h)^2 for the borderline check.
double comRatio(const ParticleStore& s, std::size_t i, const PhysicsParams& P,
                const SurfaceParams& S) {
  double ox = 0, oy = 0, oz = 0, m = 0;
  for (std::size_t j = 0; j < s.size(); ++j) {
    if (s.kind[j] != kFluid) continue;
    const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], dz = s.z[j] - s.z[i];
    if (dx * dx + dy * dy + dz * dz >= P.support2) continue;
    ox += s.mass[j] * dx;
    oy += s.mass[j] * dy;
    oz += s.mass[j] * dz;
    m += s.mass[j];
  }
  const double t = S.com_threshold * P.h;
  return (ox * ox + oy * oy + oz * oz) / (m * m) / (t * t);
}

TEST(GpuBackend, SurfaceMatchesCpu) {
  SPH_NEED_GPU();
  Scene base = damBreak();
  Simulation sc(base, cpu(), 64);
  Simulation sg(base, gpu(), 64);
  sc.initialise();
  sg.initialise();
  for (int s = 0; s < 3; ++s) {
    const auto a = sc.backend().surfaceParticles(), b = sg.backend().surfaceParticles();
    EXPECT_GT(a.size(), 0u);
    if (s == 0) {
      EXPECT_EQ(a, b) << "initial state: identical input, identical sorted indices";
    }
    // Later steps: positions differ by rounding, so compare the particles (ids); a difference
    // is tolerated only for a particle on the threshold to rounding (ratio 1 within 1e-5), and
    // at most 2 of them.
    ParticleStore st_c = sc.snapshot(), st_g = sg.snapshot();
    std::vector<uint32_t> ids_c, ids_g, diff;
    for (uint32_t i : a) ids_c.push_back(st_c.id[i]);
    for (uint32_t i : b) ids_g.push_back(st_g.id[i]);
    std::sort(ids_c.begin(), ids_c.end());
    std::sort(ids_g.begin(), ids_g.end());
    std::set_symmetric_difference(ids_c.begin(), ids_c.end(), ids_g.begin(), ids_g.end(),
                                  std::back_inserter(diff));
    for (uint32_t id : diff) {
      std::size_t i = 0;
      while (st_c.id[i] != id) ++i;
      EXPECT_NEAR(comRatio(st_c, i, base.phys, base.surf), 1.0, 1e-5) << "particle id " << id;
    }
    EXPECT_LE(diff.size(), 2u);
    std::printf("    surface after step %d: %zu particles, %zu differ\n", s, a.size(),
                diff.size());
    sc.step();
    sg.step();
  }
}

TEST(GpuBackend, GuardReportsNaNVelocityWithId) {
  SPH_NEED_GPU();
  Scene base = damBreak();
  const uint32_t bad_id = 1234;
  ASSERT_LT(bad_id, base.n_fluid);
  base.particles.vx[bad_id] = std::numeric_limits<float>::quiet_NaN();
  for (int use_gpu = 0; use_gpu < 2; ++use_gpu) {
    SCOPED_TRACE(use_gpu ? "gpu" : "cpu");
    Simulation sim(base, use_gpu ? gpu() : cpu(), 64);
    sim.initialise();
    try {
      sim.step();
      ADD_FAILURE() << "no SimulationError";
    } catch (const SimulationError& e) {
      EXPECT_EQ(e.particleId(), bad_id);
      EXPECT_EQ(e.step(), 1);
      EXPECT_TRUE(sim.lastStatus().flags & kStatusNaN);
      EXPECT_NE(std::string(e.what()).find(std::to_string(bad_id)), std::string::npos) << e.what();
    }
  }
}

TEST(GpuBackend, StageTimesAndMemory) {
  SPH_NEED_GPU();
  RandomScene r = randomScene(300000, 5u);
  r.phys.density_max = 1e30f;
  auto g = gpu(64, true);
  g->setParams(r.phys, r.surf);
  g->upload(r.s);
  g->buildNeighbours();
  g->computeDensity();
  g->computeForces();
  g->integrate(1e-5f);
  g->surfaceParticles();
  const auto t = g->stageTimesMs();
  std::set<std::string> names;
  for (const auto& kv : t) {
    names.insert(kv.first);
    EXPECT_GE(kv.second, 0.0);
  }
  EXPECT_EQ(names, (std::set<std::string>{"keys+sort", "blocks", "density", "forces+integrate",
                                          "surface"}));
  const double per = double(g->memoryBytes()) / double(r.s.size());
  std::printf("    GPU memory: %zu bytes = %.1f bytes/particle\n", g->memoryBytes(), per);
  EXPECT_LE(per, 120.0);
  g->resetStageTimes();
  EXPECT_TRUE(g->stageTimesMs().empty());
}

// The small dam break with the continuity density and the given diffusion term.
Scene damBreakContinuity(const std::string& diffusion) {
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  SceneConfig cfg = loadScene(
      path, {"particles.spacing=0.04", "output.interval=0", "container.max=[0.8, 0.6, 0.85]",
             "domain.min=[-0.2, -0.2, -0.2]", "domain.max=[1.0, 0.8, 1.2]",
             "sph.density=\"continuity\"", "sph.density_diffusion=\"" + diffusion + "\""});
  Scene sc = buildScene(cfg);
  computeBoundaryMasses(sc.particles, sc.phys, cfg.rest_density);
  return sc;
}

TEST(GpuBackend, DensityDiffusionPassMatchesCpu) {
  SPH_NEED_GPU();
  for (const char* diffusion : {"none", "molteni", "fourtakas"}) {
    SCOPED_TRACE(std::string("continuity, diffusion ") + diffusion);
    Scene sc = damBreakContinuity(diffusion);
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    ParticleStore& s = sc.particles;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s.kind[i] != kFluid) continue;
      s.vx[i] = 0.2f * u(rng), s.vy[i] = 0.2f * u(rng), s.vz[i] = 0.2f * u(rng);
      s.rho[i] *= 1.0f + 0.002f * u(rng);
    }
    for (int tpp : {1, 2}) {
      BackendOptions opt;
      opt.max_block_particles = 64;
      opt.threads_per_particle = tpp;
      opt.gpu_debug = true;
      std::string why;
      auto g = makeCudaBackend(opt, &why);
      ASSERT_TRUE(g) << why;
      auto c = cpu();
      buildBoth(*c, *g, s, sc.phys, sc.surf);
      const float dt = 2e-4f;
      c->setDensityStep(dt);
      g->setDensityStep(dt);
      c->computeFluidDensity(Pieces::kAll);
      g->computeFluidDensity(Pieces::kAll);
      ParticleStore a, b;
      c->download(a);
      g->download(b);
      ASSERT_EQ(a.size(), b.size());
      double change = 0, diff = 0, dp = 0;
      for (std::size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a.id[i], b.id[i]);
        if (a.kind[i] != kFluid) continue;
        change = std::max(change, std::abs(double(a.rho[i]) - s.rho[a.id[i]]));
        diff = std::max(diff, std::abs(double(a.rho[i]) - b.rho[i]));
        dp = std::max(dp, std::abs(double(a.p[i]) - b.p[i]) / (std::abs(a.p[i]) + sc.phys.eos.B));
      }
      std::printf("    %s, tpp %d: max |drho| %.4g, CPU vs GPU %.3g kg/m^3, |dp| / (|p| + B) %.3g\n",
                  diffusion, tpp, change, diff, dp);
      EXPECT_GT(change, 0.05) << "the pass must change the densities";
      EXPECT_LE(diff, 1e-4 * change + 2.5e-4);
      EXPECT_LE(dp, 1e-4);
    }
  }
}

TEST(GpuBackend, DensityDiffusionDamBreakMatchesCpu) {
  SPH_NEED_GPU();
  for (const char* diffusion : {"molteni", "fourtakas"}) {
    SCOPED_TRACE(std::string("continuity, diffusion ") + diffusion);
    Scene base = damBreakContinuity(diffusion);
    const SideBySide r = runSideBySide(base, 200);
    ASSERT_EQ(r.cpu.size(), r.gpu.size());
    const double dx = r.dx, drho = r.drho, moved = r.moved, extent = r.extent;
    std::printf("    %s, 200 steps (t = %.4f s): max |dx| CPU vs GPU = %.3g m, max |drho| = %.3g "
                "kg/m^3, max fall = %.3g m\n",
                diffusion, r.time, dx, drho, moved);
    EXPECT_LE(dx, 1e-3 * extent);
    EXPECT_LE(drho, 0.002 * base.cfg.rest_density);
    EXPECT_GT(moved, 10 * dx) << "the column must have moved far more than the backends differ";
  }
}

// sph.wall_density = "extrapolated" (kernels/pair_terms.cuh): the density pass (walls summed
// apart, the fluid sum normalised) on random input with walls and on the dam break, then 200
// steps of the dam break, GPU against CPU.
TEST(GpuBackend, ExtrapolatedWallDensityMatchesCpu) {
  SPH_NEED_GPU();
  {
    SCOPED_TRACE("random scene, extrapolated walls");
    RandomScene r = randomScene(30000, 7u);
    r.phys.wall_density = WallDensity::kExtrapolated;
    r.phys.hydrostatic_drho = Vec3{0.0f, 0.0f, -1000.0f * 9.81f / (r.phys.c0 * r.phys.c0)};
    auto c = cpu();
    auto g = gpu();
    buildBoth(*c, *g, r.s, r.phys, r.surf);
    expectDensityClose(*c, *g, r.phys);
  }
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  SceneConfig cfg = loadScene(
      path, {"particles.spacing=0.04", "output.interval=0", "container.max=[0.8, 0.6, 0.85]",
             "domain.min=[-0.2, -0.2, -0.2]", "domain.max=[1.0, 0.8, 1.2]",
             "sph.wall_density=\"extrapolated\""});
  Scene base = buildScene(cfg);
  computeBoundaryMasses(base.particles, base.phys, cfg.rest_density);
  ASSERT_EQ(base.phys.wall_density, WallDensity::kExtrapolated);
  {
    SCOPED_TRACE("dam break, extrapolated walls");
    auto c = cpu(64);
    auto g = gpu(64);
    buildBoth(*c, *g, base.particles, base.phys, base.surf);
    expectDensityClose(*c, *g, base.phys);
  }
  const SideBySide r = runSideBySide(base, 200);
  ASSERT_EQ(r.cpu.size(), r.gpu.size());
  const double dx = r.dx, drho = r.drho, moved = r.moved;
  std::printf("    extrapolated walls, 200 steps (t = %.4f s): max |dx| CPU vs GPU = %.3g m, max "
              "|drho| = %.3g kg/m^3, max fall = %.3g m\n",
              r.time, dx, drho, moved);
  EXPECT_LE(dx, 1e-3 * r.extent);
  EXPECT_LE(drho, 0.002 * cfg.rest_density);
  EXPECT_GT(moved, 10 * dx) << "the column must have moved far more than the backends differ";
}

// sph.shifting = "fickian" (kernels/shifting.cuh): the concentration gradient summed in the force
// pass and the shift in the integration, 200 steps of the dam break, GPU against CPU.
TEST(GpuBackend, ShiftingMatchesCpu) {
  SPH_NEED_GPU();
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  SceneConfig cfg = loadScene(
      path, {"particles.spacing=0.04", "output.interval=0", "container.max=[0.8, 0.6, 0.85]",
             "domain.min=[-0.2, -0.2, -0.2]", "domain.max=[1.0, 0.8, 1.2]",
             "sph.shifting=\"fickian\""});
  Scene base = buildScene(cfg);
  computeBoundaryMasses(base.particles, base.phys, cfg.rest_density);
  ASSERT_EQ(base.phys.shifting, Shifting::kFickian);
  const SideBySide r = runSideBySide(base, 200);
  ASSERT_EQ(r.cpu.size(), r.gpu.size());
  const double dx = r.dx, drho = r.drho, moved = r.moved;
  std::printf("    shifting, 200 steps (t = %.4f s): max |dx| CPU vs GPU = %.3g m, max |drho| = "
              "%.3g kg/m^3, max fall = %.3g m\n",
              r.time, dx, drho, moved);
  EXPECT_LE(dx, 1e-3 * r.extent);
  EXPECT_LE(drho, 0.002 * cfg.rest_density);
  EXPECT_GT(moved, 10 * dx) << "the column must have moved far more than the backends differ";
}

}  // namespace
}  // namespace sph
