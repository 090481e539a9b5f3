// Distribution over MPI ranks (dist/domain.h): decomposition, migration, halo against brute
// force, rank-count independence of WCSPH and PCISPH dam breaks, rebalancing and the all-reduced
// guards, on the CPU backend (CI); on a GPU the CUDA backend's stages against the CPU backend's
// on the same state and a CUDA run on ranks against one rank. Run at 1, 2, 3 and 4 ranks
// (tests/CMakeLists.txt).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include "backend/cpu/cpu_neighbours.h"
#include "core/config.h"
#include "core/mpi_check.h"
#include "core/log.h"
#include "dist/comm_plan.h"
#include "dist/decomposition.h"
#include "dist/domain.h"
#include "../gpu/need_gpu.h"
#include "solver/solver.h"

namespace {

using namespace sph;

int rankOf() { return mpiRank(); }
int sizeOf() { return mpiSize(); }

// Every rank's vector concatenated by rank, on every rank.
template <class T>
std::vector<T> allgather(const std::vector<T>& v) {
  static_assert(sizeof(T) == 4 || sizeof(T) == 8);
  const int p = sizeOf();
  int n = int(v.size() * sizeof(T));
  std::vector<int> counts(p), displs(p + 1, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 0; r < p; ++r) displs[r + 1] = displs[r] + counts[r];
  std::vector<T> out(std::size_t(displs[p]) / sizeof(T));
  MPI_Allgatherv(v.data(), n, MPI_BYTE, out.data(), counts.data(), displs.data(), MPI_BYTE,
                 MPI_COMM_WORLD);
  return out;
}

ParticleStore allgather(const ParticleStore& s) {
  ParticleStore a;
  a.x = allgather(s.x), a.y = allgather(s.y), a.z = allgather(s.z);
  a.vx = allgather(s.vx), a.vy = allgather(s.vy), a.vz = allgather(s.vz);
  a.rho = allgather(s.rho), a.p = allgather(s.p), a.mass = allgather(s.mass);
  a.id = allgather(s.id), a.kind = allgather(s.kind);
  return a;
}

bool anyRank(bool v) {
  int l = v ? 1 : 0, g = 0;
  MPI_Allreduce(&l, &g, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return g != 0;
}

SceneConfig coarseDamBreak(std::vector<std::string> extra = {}) {
  extra.push_back("particles.spacing=0.05");
  return loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml", extra);
}

std::unique_ptr<Backend> makeBackend(const SceneConfig& cfg, bool gpu) {
  BackendOptions opt;
  opt.max_block_particles = cfg.max_block_particles;
  if (!gpu) return makeCpuBackend(opt);
  std::string why;
  auto b = makeCudaBackend(opt, &why);
  if (!b) throw std::runtime_error("no CUDA backend: " + why);
  return b;
}

std::unique_ptr<Simulation> makeDist(const SceneConfig& cfg, bool gpu = false) {
  return std::make_unique<Simulation>(MPI_COMM_WORLD, buildScene(cfg), makeBackend(cfg, gpu));
}



// Owned particles per rank under the decomposition, summed over the ranks.
std::vector<long long> loads(const Decomposition& d, const std::vector<SortKey>& mine) {
  std::vector<long long> c(sizeOf(), 0), g(sizeOf(), 0);
  for (SortKey k : mine) ++c[d.owner(k)];
  MPI_Allreduce(c.data(), g.data(), sizeOf(), MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  return g;
}

TEST(Decomposition, ExactBalanceWithManyEqualKeys) {
  // Skewed input: rank r holds 400 (r + 1) particles, all with one of 3 keys (ties split by id).
  std::mt19937 rng(17 + rankOf());
  const int n_local = 400 * (rankOf() + 1);
  long long offset = 0, n = n_local;
  MPI_Exscan(&n, &offset, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (rankOf() == 0) offset = 0;
  std::vector<SortKey> sk(n_local);
  for (int i = 0; i < n_local; ++i) sk[i] = sortKey(uint32_t(rng() % 3) * 1000u, uint32_t(offset + i));
  Decomposition d(MPI_COMM_WORLD);
  d.balance(sk);
  const auto g = loads(d, sk);
  const long long total = std::accumulate(g.begin(), g.end(), 0LL);
  const long long lo = total / sizeOf(), hi = (total + sizeOf() - 1) / sizeOf();
  for (int r = 0; r < sizeOf(); ++r) {
    EXPECT_GE(g[r], lo) << "rank " << r;
    EXPECT_LE(g[r], hi) << "rank " << r;
  }
  EXPECT_LE(double(*std::max_element(g.begin(), g.end())), 1.05 * double(total) / sizeOf());
  EXPECT_LE(d.imbalance(std::size_t(g[rankOf()])), 0.05);
  // Ranges tile [0, 2^62) in rank order.
  EXPECT_EQ(d.begin(0), 0u);
  EXPECT_EQ(d.end(sizeOf() - 1), kSortKeyEnd);
  for (int r = 0; r + 1 < sizeOf(); ++r) EXPECT_EQ(d.end(r), d.begin(r + 1));
}

TEST(Decomposition, WeightedBalanceSplitsTheLoad) {
  // Fluid (weight 4) at low keys, walls (weight 1) at high keys: by count rank 0 would take
  // most of the fluid; by weight every rank's load is within one particle's weight of W/P.
  const int n_local = 3000;
  long long offset = 0, n = n_local;
  MPI_Exscan(&n, &offset, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (rankOf() == 0) offset = 0;
  std::vector<SortKey> sk(n_local);
  std::vector<uint32_t> w(n_local);
  for (int i = 0; i < n_local; ++i) {
    const uint32_t id = uint32_t(offset + i);
    sk[i] = sortKey(id * 7u, id);
    w[i] = id % 3 == 0 ? 4u : 1u;
  }
  Decomposition d(MPI_COMM_WORLD);
  d.balance(sk, w);
  std::vector<long long> c(sizeOf(), 0), g(sizeOf(), 0);
  for (int i = 0; i < n_local; ++i) c[d.owner(sk[i])] += w[i];
  MPI_Allreduce(c.data(), g.data(), sizeOf(), MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  const long long total = std::accumulate(g.begin(), g.end(), 0LL);
  for (int r = 0; r < sizeOf(); ++r) {
    EXPECT_LE(std::abs(double(g[r]) - double(total) / sizeOf()), 4.0) << "rank " << r;
  }
}

TEST(Decomposition, MoreRanksThanParticles) {
  std::vector<SortKey> sk;
  if (rankOf() == 0) sk = {sortKey(5, 0)};
  Decomposition d(MPI_COMM_WORLD);
  d.balance(sk);
  const auto g = loads(d, sk);
  EXPECT_EQ(std::accumulate(g.begin(), g.end(), 0LL), 1);
  EXPECT_EQ(*std::max_element(g.begin(), g.end()), 1);
  EXPECT_EQ(g[sizeOf() - 1], 1);  // rank r holds global positions [floor(rN/P), floor((r+1)N/P))
}

TEST(Migration, ConservesCountsIdsAndFields) {
  // Random particles, all created on rank 0 (worst case), fields derived from the id, moved by
  // the backend's stages (Domain::redistribute).
  PhysicsParams phys{};
  phys.grid = makeGrid({0, 0, 0}, {1, 1, 1}, 0.05);
  phys.domain_max = Vec3{1, 1, 1};
  MortonTables tables;
  fillMortonTables(tables);
  const uint32_t n_total = 3000;
  ParticleStore s;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  if (rankOf() == 0)
    for (uint32_t i = 0; i < n_total; ++i) {
      s.push(u(rng), u(rng), u(rng), 0.5f * float(i), -float(i), 1.0f, float(i + 1), i % 2);
      s.rho.back() = float(i) + 0.25f;
    }
  Domain d(MPI_COMM_WORLD);
  d.setWallWeight(1.0);  // balance by count here
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(phys, SurfaceParams{});
  std::vector<uint32_t> keys;
  for (int round = 0; round < 3; ++round) {
    computeKeys(tables, phys.grid, s, keys);
    std::vector<SortKey> sk(keys.size());
    std::vector<uint8_t> wall(keys.size());
    for (std::size_t i = 0; i < keys.size(); ++i) sk[i] = sortKey(keys[i], s.id[i]), wall[i] = s.kind[i];
    if (round < 2) d.balance(sk, wall);  // round 2 migrates with the old ranges
    b->upload(s);
    d.redistribute(*b, 1e9, round);
    ParticleStore all;
    b->download(all);
    s = ParticleStore{};
    for (std::size_t i = 0; i < all.size(); ++i)
      if (!isGhost(all.kind[i])) s.pushRecord(all.record(i));
    ASSERT_EQ(s.size(), b->ownedCount());
    // Count, ids and fields.
    const auto ids = allgather(s.id);
    ASSERT_EQ(ids.size(), n_total) << "round " << round;
    std::vector<uint32_t> sorted(ids);
    std::sort(sorted.begin(), sorted.end());
    for (uint32_t i = 0; i < n_total; ++i) ASSERT_EQ(sorted[i], i) << "round " << round;
    computeKeys(tables, phys.grid, s, keys);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const uint32_t id = s.id[i];
      ASSERT_EQ(s.vx[i], 0.5f * float(id));
      ASSERT_EQ(s.vy[i], -float(id));
      ASSERT_EQ(s.mass[i], float(id + 1));
      ASSERT_EQ(s.rho[i], float(id) + 0.25f);
      ASSERT_EQ(s.kind[i], id % 2);
      const SortKey k = sortKey(keys[i], id);
      if (i > 0) {
        ASSERT_LT(sortKey(keys[i - 1], s.id[i - 1]), k) << "owned in (key, id) order";
      }
      if (sizeOf() > 1) {
        ASSERT_GE(k, d.decomposition()->begin(rankOf()));
        ASSERT_LT(k, d.decomposition()->end(rankOf()));
      }
    }
    if (round < 2) {
      long long mx = 0, n = (long long)s.size();
      MPI_Allreduce(&n, &mx, 1, MPI_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
      EXPECT_LE(double(mx), 1.05 * n_total / sizeOf());
    }
    // Move everything a little for the next round.
    for (std::size_t i = 0; i < s.size(); ++i) {
      s.x[i] = std::clamp(s.x[i] + 0.2f * (u(rng) - 0.5f), 0.0f, 0.999f);
      s.z[i] = std::clamp(s.z[i] + 0.2f * (u(rng) - 0.5f), 0.0f, 0.999f);
    }
  }
}

TEST(Halo, GhostsEqualBruteForceAndOwnedInRange) {
  const SceneConfig cfg = coarseDamBreak();
  auto sim = makeDist(cfg);
  sim->initialise();
  const int shift = sim->scene().phys.grid.block_shift;
  MortonTables tables;
  fillMortonTables(tables);
  for (int check = 0; check < 2; ++check) {
    if (check == 1) {
      for (int i = 0; i < 30; ++i) sim->step();
      sim->prepareStep();
    }
    const ParticleStore own = sim->snapshot();
    const ParticleStore ghosts = sim->ghosts();
    if (sizeOf() == 1) {
      EXPECT_EQ(ghosts.size(), 0u);
      continue;
    }
    const Decomposition& d = *sim->domain().decomposition();
    std::vector<uint32_t> keys;
    computeKeys(tables, sim->scene().phys.grid, own, keys);
    std::set<uint32_t> needed;
    for (std::size_t i = 0; i < own.size(); ++i) {
      const SortKey k = sortKey(keys[i], own.id[i]);
      ASSERT_GE(k, d.begin(rankOf()));
      ASSERT_LT(k, d.end(rankOf()));
      ASSERT_FALSE(isGhost(own.kind[i]));
      const uint32_t bk = blockKeyOf(keys[i], shift);
      for (int t = 0; t < 27; ++t) {
        const uint32_t nk = neighbourBlockKey(bk, shift, t % 3 - 1, (t / 3) % 3 - 1, t / 9 - 1);
        if (nk != 0xFFFFFFFFu) needed.insert(nk);
      }
    }
    const ParticleStore all = allgather(own);
    std::vector<uint32_t> all_keys;
    computeKeys(tables, sim->scene().phys.grid, all, all_keys);
    std::vector<uint32_t> expect, got(ghosts.id);
    for (std::size_t j = 0; j < all.size(); ++j)
      if (d.owner(sortKey(all_keys[j], all.id[j])) != rankOf() &&
          needed.count(blockKeyOf(all_keys[j], shift)))
        expect.push_back(all.id[j]);
    std::sort(expect.begin(), expect.end());
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, expect) << "rank " << rankOf() << ", check " << check;
    for (auto k : ghosts.kind) ASSERT_TRUE(isGhost(k));
    const bool some_ghosts = anyRank(!got.empty());
    if (sizeOf() > 1) {
      EXPECT_TRUE(some_ghosts);
    }
  }
}

// The overlap's split passes on ranks (domain.h): after the stages of a step in motion, the
// pieces holding exports alone give every export its density and wall pressure (what the
// refresh sends while the rest is computed), and the two parts give the whole pass bitwise.
// interior: the fluid density of the interior pieces runs during the ghost records' exchange
// (on the owned particles alone, before the merge), then the exporting and the border pieces;
// the three parts give the whole pass bitwise.
void expectSplitPassesEqualTheWholePass(bool gpu, bool interior = false) {
  const SceneConfig cfg = coarseDamBreak();
  ParticleStore part;
  std::vector<SortKey> sk;
  std::vector<uint8_t> wall;
  const Scene scene = buildScene(cfg);
  {
    auto sim = makeDist(cfg);
    for (int i = 0; i < 30; ++i) sim->step();
    part = sim->snapshot();
  }
  MortonTables tables;
  fillMortonTables(tables);
  std::vector<uint32_t> keys;
  computeKeys(tables, scene.phys.grid, part, keys);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    sk.push_back(sortKey(keys[i], part.id[i]));
    wall.push_back(part.kind[i] != kFluid);
  }
  // Stale densities: the passes must write every value the refresh reads.
  for (std::size_t i = 0; i < part.size(); ++i) part.rho[i] = part.p[i] = -1.0f;
  Domain d(MPI_COMM_WORLD);
  d.balance(sk, wall);
  auto b = makeBackend(cfg, gpu);
  b->setParams(scene.phys, scene.surf);
  b->upload(part);
  bool ran = false;
  const bool early = d.redistribute(*b, 1e9, 0, nullptr, [&] {
    if (!interior) return;
    b->computeFluidDensity(Pieces::kInterior);
    ran = true;
  });
  EXPECT_EQ(early, sizeOf() > 1) << "the hook runs on ranks, with the overlap";
  EXPECT_EQ(ran, interior && sizeOf() > 1);
  const std::size_t np = b->blockList().piece_start.size();
  auto words = [&](HaloField f) {
    std::size_t w = 0;
    const uint32_t* p = b->packRefresh(f, &w);
    b->refreshPacked();
    return std::vector<uint32_t>(p, p + w);
  };
  b->computeFluidDensity(Pieces::kExporting);
  const auto fluid_early = words(HaloField::kFluidRhoP);
  b->computeFluidDensity(ran ? Pieces::kBorderRest : Pieces::kRest);
  b->computeWallPressure(Pieces::kExporting);
  const auto wall_early = words(HaloField::kWallRhoP);
  b->computeWallPressure(Pieces::kRest);
  ParticleStore split, whole;
  b->download(split);
  b->computeDensity();
  b->download(whole);
  EXPECT_EQ(fluid_early, words(HaloField::kFluidRhoP)) << "rank " << rankOf();
  EXPECT_EQ(wall_early, words(HaloField::kWallRhoP)) << "rank " << rankOf();
  ASSERT_EQ(split.size(), whole.size());
  EXPECT_EQ(std::memcmp(split.rho.data(), whole.rho.data(), 4 * split.size()), 0);
  EXPECT_EQ(std::memcmp(split.p.data(), whole.p.data(), 4 * split.size()), 0);
  std::size_t stale = 0;
  for (std::size_t i = 0; i < whole.size(); ++i)
    stale += !isGhost(whole.kind[i]) && whole.rho[i] == -1.0f;
  EXPECT_EQ(stale, 0u) << "owned particles the passes did not reach";
  EXPECT_EQ(b->numPieces(), np);
  if (sizeOf() > 1) {
    EXPECT_GT(b->exportingPieces(), 0u);
    EXPECT_LT(b->exportingPieces() + b->interiorPieces(), np) << "border pieces left";
    EXPECT_FALSE(fluid_early.empty());
    EXPECT_TRUE(anyRank(b->interiorPieces() > 0));
  } else {
    EXPECT_EQ(b->exportingPieces(), 0u);
    EXPECT_EQ(b->interiorPieces(), 0u);
  }
}

TEST(Halo, SplitPassesEqualTheWholePass) { expectSplitPassesEqualTheWholePass(false); }
TEST(Halo, InteriorDuringExchangeThenBorderEqualTheWholePass) {
  expectSplitPassesEqualTheWholePass(false, true);
}

// `steps` steps of cfg on all ranks against one rank (on rank 0), bitwise, by particle id.
void expectBitwiseEqualToOneRank(const SceneConfig& cfg, int steps, bool gpu,
                                 std::uint64_t min_rebalances = 0) {
  auto sim = makeDist(cfg, gpu);
  for (int i = 0; i < steps; ++i) sim->step();
  if (sizeOf() > 1) {
    EXPECT_GE(sim->domain().stats().rebalances, min_rebalances);
  }
  const ParticleStore dist = sim->gather(0);
  const std::size_t n = sim->globalCount();
  if (rankOf() != 0) return;
  Simulation serial(buildScene(cfg), makeBackend(cfg, gpu));
  for (int i = 0; i < steps; ++i) serial.step();
  const ParticleStore ref = serial.snapshot();
  EXPECT_EQ(serial.time(), sim->time());
  ASSERT_EQ(ref.size(), n);
  ASSERT_EQ(dist.size(), n);
  std::vector<uint32_t> by_id_ref(n), by_id_dist(n);
  for (std::size_t i = 0; i < n; ++i) by_id_ref[ref.id[i]] = uint32_t(i), by_id_dist[dist.id[i]] = uint32_t(i);
  std::size_t differ = 0;
  float max_diff = 0;
  for (std::size_t id = 0; id < n; ++id) {
    const uint32_t a = by_id_ref[id], b = by_id_dist[id];
    const float va[8] = {ref.x[a], ref.y[a], ref.z[a], ref.vx[a], ref.vy[a], ref.vz[a], ref.rho[a], ref.p[a]};
    const float vb[8] = {dist.x[b], dist.y[b], dist.z[b], dist.vx[b], dist.vy[b], dist.vz[b], dist.rho[b], dist.p[b]};
    if (std::memcmp(va, vb, sizeof va) != 0) ++differ;
    for (int c = 0; c < 8; ++c) max_diff = std::max(max_diff, std::abs(va[c] - vb[c]));
    ASSERT_EQ(ref.kind[a], dist.kind[b]);
  }
  EXPECT_EQ(differ, 0u) << "particles whose position, velocity, density or pressure differ "
                           "bitwise; max difference "
                        << max_diff;
}

TEST(DamBreak, HundredStepsBitwiseEqualToOneRank) {
  expectBitwiseEqualToOneRank(coarseDamBreak(), 100, false);
}

TEST(DamBreak, BitwiseEqualToOneRankThroughRebalances) {
  // A tight threshold re-splits the key ranges during the run: the particles that migrate in
  // the step of a rebalance must move once, not twice.
  expectBitwiseEqualToOneRank(coarseDamBreak({"distribution.rebalance_threshold=0.0001"}), 100,
                              false, 1);
}

TEST(DamBreak, InteriorDuringExchangeBitwiseEqualToOneRank) {
  // The interior pieces' fluid density while the ghost records are exchanged (domain.h).
  expectBitwiseEqualToOneRank(coarseDamBreak({"distribution.interior_during_exchange=\"on\""}),
                              60, false);
}

TEST(DamBreak, WithoutOverlapBitwiseEqualToOneRank) {
  // distribution.overlap = false: whole passes, then the refresh.
  expectBitwiseEqualToOneRank(coarseDamBreak({"distribution.overlap=false"}), 60, false);
}

TEST(DamBreak, ContinuityDensityBitwiseEqualToOneRank) {
  // rho is state here: migrants and ghosts carry it, and the split density pass must read the
  // neighbours' densities of before its first part (kernels/density_rate.cuh).
  for (const char* diffusion : {"molteni", "fourtakas"})
    expectBitwiseEqualToOneRank(coarseDamBreak({"sph.density=\"continuity\"",
                                                std::string("sph.density_diffusion=\"") +
                                                    diffusion + "\""}),
                                100, false);
}

TEST(DamBreak, ExtrapolatedWallDensityBitwiseEqualToOneRank) {
  // sph.wall_density = "extrapolated" reads only positions, kinds and wall masses of the
  // neighbours (kernels/pair_terms.cuh), which every ghost record carries.
  expectBitwiseEqualToOneRank(coarseDamBreak({"sph.wall_density=\"extrapolated\""}), 100, false);
}

TEST(DamBreak, ShiftingBitwiseEqualToOneRank) {
  // sph.shifting = "fickian" sums over the neighbours' positions and masses in the force pass
  // (kernels/shifting.cuh), which every ghost record carries, and keeps nothing past the step.
  expectBitwiseEqualToOneRank(coarseDamBreak({"sph.shifting=\"fickian\""}), 100, false);
}

TEST(DamBreak, PcisphBitwiseEqualToOneRank) {
  // A ghost refresh of x* and of rho/p per pressure iteration, and the global error decides.
  expectBitwiseEqualToOneRank(coarseDamBreak({"solver.method=\"pcisph\""}), 40, false);
}

TEST(Rebalance, MaxLoadWithinFivePercentOfMean) {
  const SceneConfig cfg = coarseDamBreak({"distribution.rebalance_threshold=0.01"});
  auto sim = makeDist(cfg);
  sim->initialise();
  for (int i = 0; i < 40; ++i) {
    sim->prepareStep();  // after a rebalance (imbalance > 1%) the load is exact
    const double imb = sim->domain().loadImbalance(sim->backend());
    ASSERT_LE(imb, 0.05) << "step " << i;
    sim->step();
  }
  if (sizeOf() > 1) {
    EXPECT_GE(sim->domain().decomposition()->rebalances(), 1);
  }
}

TEST(Guards, FirstFlaggedRankStopsEveryRankWithTheSerialMessage) {
  // A tight density band trips within a few steps, somewhere in the column's bottom.
  const SceneConfig cfg = coarseDamBreak({"guards.density_max_ratio=1.001"});
  auto sim = makeDist(cfg);
  std::string msg;
  long long step = -1;
  try {
    for (int i = 0; i < 200; ++i) sim->step();
  } catch (const SimulationError& e) {
    msg = e.what();
    step = e.step();
  }
  ASSERT_GE(step, 0) << "the guard did not trip";
  long long mx = 0, mn = 0;
  MPI_Allreduce(&step, &mx, 1, MPI_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(&step, &mn, 1, MPI_LONG_LONG, MPI_MIN, MPI_COMM_WORLD);
  EXPECT_EQ(mn, mx) << "every rank stops at the same step";
  if (sizeOf() > 1) {
    EXPECT_NE(msg.find(" of " + std::to_string(sizeOf()) + "]"), std::string::npos) << msg;
  }
  if (rankOf() != 0) return;
  BackendOptions opt;
  Simulation serial(buildScene(cfg), makeCpuBackend(opt));
  std::string ref;
  try {
    for (int i = 0; i < 200; ++i) serial.step();
  } catch (const SimulationError& e) {
    ref = e.what();
  }
  EXPECT_EQ(msg.substr(0, ref.size()), ref);
}

// ---- open scenes: emitters and outflow on ranks -------------------------------------------------

// The water jet (coarse) with a second nozzle just inside the domain's +x face: its particles
// leave the domain within ~50 steps and are removed (domain.outflow = "remove").
SceneConfig coarseJet(std::vector<std::string> extra = {}) {
  std::vector<std::string> sets{"particles.spacing=0.025", "emitter[1].position=[0.58,0.25,0.9]",
                                "emitter[1].direction=[1,0,0]", "emitter[1].radius=0.02",
                                "emitter[1].speed=2"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return loadScene(std::string(SPH_SOURCE_DIR) + "/configs/water_jet.toml", sets);
}

// `steps` steps of an open scene on all ranks against one rank, bitwise by particle id (ids have
// gaps: the emitters count from the walls' last id, the outflow takes some out), and the same
// emitted and removed counts. Returns the removed count.
std::uint64_t expectOpenSceneBitwiseEqualToOneRank(const SceneConfig& cfg, int steps, bool gpu,
                                                   std::uint64_t min_rebalances = 0) {
  auto sim = makeDist(cfg, gpu);
  for (int i = 0; i < steps; ++i) sim->step();
  if (sizeOf() > 1) {
    EXPECT_GE(sim->domain().stats().rebalances, min_rebalances);
  }
  const ParticleStore dist = sim->gather(0);
  const std::size_t n = sim->globalCount();
  EXPECT_EQ(std::uint64_t(n), sim->particleCount()) << "the count every rank keeps";
  const std::uint64_t removed = sim->removedCount(), emitted = sim->emittedCount();
  std::uint64_t r[2] = {removed, emitted}, mx[2] = {0, 0};
  MPI_Allreduce(r, mx, 2, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_EQ(mx[0], removed) << "every rank counts the same removals";
  EXPECT_EQ(mx[1], emitted);
  if (rankOf() != 0) return removed;
  Simulation serial(buildScene(cfg), makeBackend(cfg, gpu));
  for (int i = 0; i < steps; ++i) serial.step();
  const ParticleStore ref = serial.snapshot();
  EXPECT_EQ(serial.time(), sim->time());
  EXPECT_EQ(serial.removedCount(), removed);
  EXPECT_EQ(serial.emittedCount(), emitted);
  EXPECT_EQ(ref.size(), n);
  EXPECT_EQ(dist.size(), n);
  std::map<uint32_t, std::size_t> at;
  for (std::size_t i = 0; i < dist.size(); ++i) at[dist.id[i]] = i;
  std::size_t differ = 0, missing = 0;
  for (std::size_t a = 0; a < ref.size(); ++a) {
    auto it = at.find(ref.id[a]);
    if (it == at.end()) {
      ++missing;
      continue;
    }
    const ParticleRecord ra = ref.record(a), rb = dist.record(it->second);
    differ += std::memcmp(&ra, &rb, sizeof ra) != 0;
  }
  EXPECT_EQ(missing, 0u) << "ids of the one-rank run missing on the ranks";
  EXPECT_EQ(differ, 0u) << "particles that differ bitwise from the one-rank run";
  return removed;
}

TEST(OpenScene, JetWithOutflowBitwiseEqualToOneRank) {
  const SceneConfig cfg = coarseJet();
  const std::uint64_t removed = expectOpenSceneBitwiseEqualToOneRank(cfg, 120, false);
  if (rankOf() == 0) {
    EXPECT_GT(removed, 0u) << "the second nozzle's particles left the domain";
  }
}

TEST(OpenScene, JetThroughRebalancesBitwiseEqualToOneRank) {
  // The growing count unbalances the ranks: a tight threshold re-splits them while particles
  // arrive.
  expectOpenSceneBitwiseEqualToOneRank(coarseJet({"distribution.rebalance_threshold=0.001"}), 80,
                                       false, 1);
}

// ---- the CUDA backend's distribution stages (GPU machine: SPH_REQUIRE_GPU=1) ----------------

// Records compared bitwise, field by field.
void expectSameRecords(const ParticleRecord* a, const ParticleRecord* b, std::size_t n,
                       const char* what) {
  for (std::size_t k = 0; k < n; ++k)
    ASSERT_EQ(std::memcmp(&a[k], &b[k], sizeof(ParticleRecord)), 0)
        << what << " record " << k << " of " << n << " (id " << a[k].id << " / " << b[k].id << ")";
}

TEST(DeviceStages, MigrantsAndHaloEqualCpuBackend) {
  // The same state through both backends' stages in lockstep, exchanged once (from the CPU
  // side's buffers): every count, list, record and the sorted result must be equal.
  SPH_NEED_GPU();
  const SceneConfig cfg = coarseDamBreak();
  // A state in motion: 30 steps on the CPU, gathered, then an index slice per rank (so that
  // most particles migrate and the halo is full).
  ParticleStore all;
  {
    auto sim = makeDist(cfg);
    for (int i = 0; i < 30; ++i) sim->step();
    all = allgather(sim->snapshot());
  }
  const Scene scene = buildScene(cfg);
  const std::size_t n = all.size(), r = std::size_t(rankOf()), p = std::size_t(sizeOf());
  std::vector<uint32_t> mine;
  for (std::size_t i = n * r / p; i < n * (r + 1) / p; ++i) mine.push_back(uint32_t(i));
  ParticleStore part = all;
  part.permute(mine);
  auto cpu = makeBackend(cfg, false), gpu = makeBackend(cfg, true);
  for (Backend* b : {cpu.get(), gpu.get()}) {
    b->setParams(scene.phys, scene.surf);
    b->upload(part);
  }
  MortonTables tables;
  fillMortonTables(tables);
  std::vector<uint32_t> keys;
  computeKeys(tables, scene.phys.grid, part, keys);
  std::vector<SortKey> sk(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) sk[i] = sortKey(keys[i], part.id[i]);
  Decomposition d(MPI_COMM_WORLD);
  d.balance(sk);
  const int me = rankOf();
  // 1-3 owners and migration.
  const std::size_t nm = cpu->assignOwners(d.splitters(), me);
  ASSERT_EQ(gpu->assignOwners(d.splitters(), me), nm);
  const ParticleRecord* mc = cpu->packMigrants();
  const ParticleRecord* mg = gpu->packMigrants();
  expectSameRecords(mc, mg, nm, "migrant");
  std::vector<std::int64_t> counts(sizeOf(), 0);
  for (std::size_t k = 0; k < nm; ++k) ++counts[mc[k].aux];
  std::vector<ParticleRecord> send(mc, mc + nm), recv;
  std::stable_sort(send.begin(), send.end(),
                   [](const ParticleRecord& a, const ParticleRecord& b) { return a.aux < b.aux; });
  CommPlan plan;
  plan.buildFromCounts(MPI_COMM_WORLD, counts);
  recv.resize(plan.numImport());
  plan.exchangeRaw(reinterpret_cast<const uint32_t*>(send.data()), kRecordWords,
                   reinterpret_cast<uint32_t*>(recv.data()));
  cpu->appendOwned(recv.data(), recv.size());
  gpu->appendOwned(recv.data(), recv.size());
  ASSERT_EQ(cpu->ownedCount(), gpu->ownedCount());
  // 4-6 halo lists.
  int lc = 0, hc = 0, lg = 0, hg = 0;
  const std::size_t nc = cpu->haloCandidates(&lc, &hc);
  ASSERT_EQ(gpu->haloCandidates(&lg, &hg), nc);
  ASSERT_EQ(lc, lg);
  ASSERT_EQ(hc, hg);
  std::vector<std::int64_t> bcounts(sizeOf(), 0);
  std::vector<uint32_t> bsend, bc, bg;
  for (int q = std::max(lc, 0); q <= hc; ++q) {
    if (q == me) continue;
    cpu->facingBlocks(q, bc);
    gpu->facingBlocks(q, bg);
    ASSERT_EQ(bc, bg) << "blocks facing rank " << q;
    bcounts[q] = std::int64_t(bc.size());
    bsend.insert(bsend.end(), bc.begin(), bc.end());
  }
  CommPlan bp;
  bp.buildFromCounts(MPI_COMM_WORLD, bcounts);
  std::vector<uint32_t> brecv(bp.numImport());
  bp.exchangeRaw(bsend.data(), 1, brecv.data());
  cpu->clearExports();
  gpu->clearExports();
  std::vector<std::int64_t> fl(sizeOf(), 0), wl(sizeOf(), 0);
  std::size_t at = 0;
  for (int q = 0; q < sizeOf(); ++q) {
    const std::size_t c = std::size_t(bp.recvCounts()[q]);
    if (c == 0) continue;
    const std::vector<uint32_t> blocks(brecv.begin() + std::ptrdiff_t(at),
                                       brecv.begin() + std::ptrdiff_t(at + c));
    at += c;
    const auto ec = cpu->selectExports(blocks), eg = gpu->selectExports(blocks);
    ASSERT_EQ(ec, eg) << "exports to rank " << q;
    fl[q] = std::int64_t(ec.first);
    wl[q] = std::int64_t(ec.second);
  }
  const std::size_t ne = std::size_t(std::accumulate(fl.begin(), fl.end(), 0LL) +
                                     std::accumulate(wl.begin(), wl.end(), 0LL));
  const ParticleRecord* xc = cpu->packExports();
  const ParticleRecord* xg = gpu->packExports();
  expectSameRecords(xc, xg, ne, "ghost export");
  CommPlan fp, wp;
  fp.buildFromCounts(MPI_COMM_WORLD, fl);
  wp.buildFromCounts(MPI_COMM_WORLD, wl);
  std::vector<ParticleRecord> ghosts(fp.numImport() + wp.numImport());
  fp.exchangeRaw(reinterpret_cast<const uint32_t*>(xc), kRecordWords,
                 reinterpret_cast<uint32_t*>(ghosts.data()));
  wp.exchangeRaw(reinterpret_cast<const uint32_t*>(xc + fp.numExport()), kRecordWords,
                 reinterpret_cast<uint32_t*>(ghosts.data() + fp.numImport()));
  cpu->appendGhosts(ghosts.data(), fp.numImport(), wp.numImport());
  gpu->appendGhosts(ghosts.data(), fp.numImport(), wp.numImport());
  // 7 the sort of owned + ghosts, the block list, and a refresh through the remapped lists.
  cpu->sortParticles();
  gpu->sortParticles();
  ParticleStore sc, sg;
  cpu->download(sc);
  gpu->download(sg);
  ASSERT_EQ(sc.size(), sg.size());
  for (std::size_t i = 0; i < sc.size(); ++i) {
    const ParticleRecord a = sc.record(i), b = sg.record(i);
    ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "particle " << i << " (id " << a.id << ")";
  }
  const BlockList blc = cpu->blockList(), blg = gpu->blockList();
  EXPECT_EQ(blc.block_keys, blg.block_keys);
  EXPECT_EQ(blc.block_start, blg.block_start);
  EXPECT_EQ(blc.piece_start, blg.piece_start);
  for (HaloField f : {HaloField::kFluidRhoP, HaloField::kWallRhoP}) {
    std::size_t wc = 0, wg = 0;
    const uint32_t* pc = cpu->packRefresh(f, &wc);
    const std::vector<uint32_t> vc(pc, pc + wc);
    const uint32_t* pg = gpu->packRefresh(f, &wg);
    gpu->refreshPacked();
    ASSERT_EQ(wc, wg);
    EXPECT_EQ(std::memcmp(vc.data(), pg, wc * 4), 0) << "refresh words of field " << int(f);
  }
  if (sizeOf() > 1) {
    EXPECT_TRUE(anyRank(!ghosts.empty()));
  }
}

TEST(DeviceStages, SplitPassesEqualTheWholePass) {
  SPH_NEED_GPU();
  expectSplitPassesEqualTheWholePass(true);
}

TEST(DeviceStages, InteriorDuringExchangeThenBorderEqualTheWholePass) {
  SPH_NEED_GPU();
  expectSplitPassesEqualTheWholePass(true, true);
}

TEST(DeviceStages, CudaRanksBitwiseEqualToOneRank) {
  SPH_NEED_GPU();
  // distribution.interior_during_exchange = auto: on for CUDA ranks (the default CUDA path).
  expectBitwiseEqualToOneRank(coarseDamBreak(), 100, true);
}

TEST(DeviceStages, CudaWithoutInteriorDuringExchangeRanksBitwiseEqualToOneRank) {
  SPH_NEED_GPU();
  expectBitwiseEqualToOneRank(coarseDamBreak({"distribution.interior_during_exchange=\"off\""}),
                              100, true);
}

TEST(DeviceStages, CudaContinuityRanksBitwiseEqualToOneRank) {
  SPH_NEED_GPU();
  expectBitwiseEqualToOneRank(
      coarseDamBreak({"sph.density=\"continuity\"", "sph.density_diffusion=\"fourtakas\""}), 100,
      true);
}

TEST(DeviceStages, CudaJetWithOutflowRanksBitwiseEqualToOneRank) {
  SPH_NEED_GPU();
  const std::uint64_t removed = expectOpenSceneBitwiseEqualToOneRank(coarseJet(), 120, true);
  if (rankOf() == 0) {
    EXPECT_GT(removed, 0u);
  }
}

TEST(DeviceStages, CudaPcisphRanksBitwiseEqualToOneRank) {
  SPH_NEED_GPU();
  expectBitwiseEqualToOneRank(coarseDamBreak({"solver.method=\"pcisph\""}), 40, true);
}

}  // namespace
