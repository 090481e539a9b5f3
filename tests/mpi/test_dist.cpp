// Distribution over MPI ranks (issue 4): decomposition, migration, halo against brute force,
// rank-count independence of a dam break, rebalancing and the all-reduced guards. Run at 1, 2,
// 3 and 4 ranks (tests/CMakeLists.txt).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>
#include <set>

#include "backend/cpu/cpu_neighbours.h"
#include "core/config.h"
#include "core/mpi_check.h"
#include "core/log.h"
#include "dist/decomposition.h"
#include "dist/halo.h"
#include "dist/migration.h"
#include "solver/distributed.h"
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

std::unique_ptr<DistributedSimulation> makeDist(const SceneConfig& cfg) {
  BackendOptions opt;
  opt.max_block_particles = cfg.max_block_particles;
  return std::make_unique<DistributedSimulation>(MPI_COMM_WORLD, buildScene(cfg),
                                                 makeCpuBackend(opt));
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
  // Random particles, all created on rank 0 (worst case), fields derived from the id.
  GridParams grid = makeGrid({0, 0, 0}, {1, 1, 1}, 0.05);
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
  std::vector<uint32_t> keys;
  Decomposition d(MPI_COMM_WORLD);
  for (int round = 0; round < 3; ++round) {
    computeKeys(tables, grid, s, keys);
    std::vector<SortKey> sk(keys.size());
    for (std::size_t i = 0; i < keys.size(); ++i) sk[i] = sortKey(keys[i], s.id[i]);
    if (round < 2) d.balance(sk);  // round 2 migrates with the old ranges
    Migration m;
    m.plan(d, s, keys);
    m.apply(s, keys);
    // Count, ids and fields.
    const auto ids = allgather(s.id);
    ASSERT_EQ(ids.size(), n_total) << "round " << round;
    std::vector<uint32_t> sorted(ids);
    std::sort(sorted.begin(), sorted.end());
    for (uint32_t i = 0; i < n_total; ++i) ASSERT_EQ(sorted[i], i) << "round " << round;
    std::vector<uint32_t> again;
    computeKeys(tables, grid, s, again);
    EXPECT_EQ(again, keys) << "keys travel with their particles";
    for (std::size_t i = 0; i < s.size(); ++i) {
      const uint32_t id = s.id[i];
      ASSERT_EQ(s.vx[i], 0.5f * float(id));
      ASSERT_EQ(s.vy[i], -float(id));
      ASSERT_EQ(s.mass[i], float(id + 1));
      ASSERT_EQ(s.rho[i], float(id) + 0.25f);
      ASSERT_EQ(s.kind[i], id % 2);
      const SortKey k = sortKey(keys[i], id);
      ASSERT_GE(k, d.begin(rankOf()));
      ASSERT_LT(k, d.end(rankOf()));
    }
    if (round < 2) {
      const auto g = loads(d, [&] {
        std::vector<SortKey> v;
        for (std::size_t i = 0; i < s.size(); ++i) v.push_back(sortKey(keys[i], s.id[i]));
        return v;
      }());
      EXPECT_LE(double(*std::max_element(g.begin(), g.end())), 1.05 * n_total / sizeOf());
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
    const ParticleStore& own = sim->owned();
    const Decomposition& d = sim->decomposition();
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
    std::vector<uint32_t> expect, got(sim->ghosts().id);
    for (std::size_t j = 0; j < all.size(); ++j)
      if (d.owner(sortKey(all_keys[j], all.id[j])) != rankOf() &&
          needed.count(blockKeyOf(all_keys[j], shift)))
        expect.push_back(all.id[j]);
    std::sort(expect.begin(), expect.end());
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, expect) << "rank " << rankOf() << ", check " << check;
    for (auto k : sim->ghosts().kind) ASSERT_TRUE(isGhost(k));
    const bool some_ghosts = anyRank(!got.empty());
    if (sizeOf() > 1) {
      EXPECT_TRUE(some_ghosts);
    }
  }
}

TEST(DamBreak, HundredStepsBitwiseEqualToOneRank) {
  const SceneConfig cfg = coarseDamBreak();
  auto sim = makeDist(cfg);
  for (int i = 0; i < 100; ++i) sim->step();
  const ParticleStore dist = sim->gather(0);
  const std::size_t n = sim->globalCount();
  if (rankOf() != 0) return;
  BackendOptions opt;
  Simulation serial(buildScene(cfg), makeCpuBackend(opt));
  for (int i = 0; i < 100; ++i) serial.step();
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
    const float va[6] = {ref.x[a], ref.y[a], ref.z[a], ref.vx[a], ref.vy[a], ref.vz[a]};
    const float vb[6] = {dist.x[b], dist.y[b], dist.z[b], dist.vx[b], dist.vy[b], dist.vz[b]};
    if (std::memcmp(va, vb, sizeof va) != 0) ++differ;
    for (int c = 0; c < 6; ++c) max_diff = std::max(max_diff, std::abs(va[c] - vb[c]));
    ASSERT_EQ(ref.kind[a], dist.kind[b]);
    ASSERT_EQ(ref.rho[a], dist.rho[b]);
  }
  EXPECT_EQ(differ, 0u) << "particles whose position or velocity differ bitwise; max difference "
                        << max_diff;
}

TEST(Rebalance, MaxLoadWithinFivePercentOfMean) {
  const SceneConfig cfg = coarseDamBreak({"distribution.rebalance_threshold=0.01"});
  auto sim = makeDist(cfg);
  sim->initialise();
  for (int i = 0; i < 40; ++i) {
    sim->prepareStep();  // after a rebalance (imbalance > 1%) the load is exact
    const double imb = sim->decomposition().imbalance(sim->owned().size());
    ASSERT_LE(imb, 0.05) << "step " << i;
    sim->step();
  }
  EXPECT_GE(sim->decomposition().rebalances(), 1);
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
  EXPECT_NE(msg.find(" of " + std::to_string(sizeOf()) + "]"), std::string::npos) << msg;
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

}  // namespace
