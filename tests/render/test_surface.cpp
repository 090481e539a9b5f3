// Surface particles (paper 4.1) on a cube and a sphere of particles on a cubic lattice, CPU
// backend. Every particle of the outer layer (one of its six lattice neighbours missing) must be
// found; no particle deeper than the support radius 2h (+ half a spacing) below the surface may
// be taken (between the two the criterion may go either way: its neighbourhood is cut off).
// The thresholds: with com_threshold = 2 (the centre of mass lies within 2h) and min_neighbours
// = 0 nothing is surface; with min_neighbours above any count everything is; an isolated
// particle is surface under the defaults.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"

using namespace sph;

namespace {

using Cell = std::tuple<int, int, int>;

const char* kScene = R"(
[domain]
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
[particles]
spacing = 0.02
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
)";

struct Result {
  std::set<Cell> cells, surface;
};

// Particles at the given lattice cells; returns the cells flagged as surface.
Result extract(const std::vector<Cell>& cells, double com = 0.25, int min_nb = 20) {
  SceneConfig cfg = parseScene(kScene, "surface_test.toml",
                               {"surface.com_threshold=" + std::to_string(com),
                                "surface.min_neighbours=" + std::to_string(min_nb)});
  Scene scene = buildScene(cfg);
  const float dx = float(cfg.spacing);
  ParticleStore s;
  for (const auto& [i, j, k] : cells)
    s.push(dx * float(i), dx * float(j), dx * float(k), 0, 0, 0, float(scene.fluid_mass), kFluid);
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(scene.phys, scene.surf);
  b->upload(s);
  b->buildNeighbours();
  const std::vector<uint32_t> surf = b->surfaceParticles();
  ParticleStore sorted;
  b->download(sorted);
  Result r;
  r.cells = std::set<Cell>(cells.begin(), cells.end());
  for (uint32_t i : surf) {
    const uint32_t id = sorted.id[i];
    r.surface.insert(cells[id]);
  }
  return r;
}

bool outerLayer(const std::set<Cell>& all, const Cell& c) {
  const auto [i, j, k] = c;
  const Cell n[6] = {{i + 1, j, k}, {i - 1, j, k}, {i, j + 1, k},
                     {i, j - 1, k}, {i, j, k + 1}, {i, j, k - 1}};
  for (const auto& q : n)
    if (!all.count(q)) return true;
  return false;
}

// Support radius in spacings: 2h = 2 * 1.2 dx.
constexpr double kSupport = 2.4;

}  // namespace

TEST(SurfaceParticles, Cube) {
  const int n = 14;
  std::vector<Cell> cells;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) cells.emplace_back(i, j, k);
  const Result r = extract(cells);
  int outer = 0, interior = 0, interior_taken = 0;
  for (const auto& c : cells) {
    const auto [i, j, k] = c;
    const int depth = std::min({i, j, k, n - 1 - i, n - 1 - j, n - 1 - k});  // spacings
    if (outerLayer(r.cells, c)) {
      ++outer;
      EXPECT_TRUE(r.surface.count(c)) << "outer-layer particle " << i << "," << j << "," << k
                                      << " not found";
    }
    if (depth > kSupport + 0.5) {
      ++interior;
      if (r.surface.count(c)) ++interior_taken;
    }
  }
  EXPECT_EQ(outer, n * n * n - (n - 2) * (n - 2) * (n - 2));
  EXPECT_GT(interior, 0);
  EXPECT_EQ(interior_taken, 0);
  std::printf("    cube %d^3: %zu surface particles, %d in the outer layer\n", n, r.surface.size(),
              outer);
}

TEST(SurfaceParticles, Sphere) {
  const double R = 9.0;  // spacings
  std::vector<Cell> cells;
  for (int k = -10; k <= 10; ++k)
    for (int j = -10; j <= 10; ++j)
      for (int i = -10; i <= 10; ++i)
        if (std::sqrt(double(i * i + j * j + k * k)) <= R) cells.emplace_back(i, j, k);
  const Result r = extract(cells);
  int outer = 0, interior = 0, interior_taken = 0;
  for (const auto& c : cells) {
    const auto [i, j, k] = c;
    const double depth = R - std::sqrt(double(i * i + j * j + k * k));
    if (outerLayer(r.cells, c)) {
      ++outer;
      EXPECT_TRUE(r.surface.count(c)) << "outer-layer particle " << i << "," << j << "," << k
                                      << " not found";
    }
    if (depth > kSupport + 1.0) {  // + 1: the lattice surface lies up to ~1 spacing inside R
      ++interior;
      if (r.surface.count(c)) ++interior_taken;
    }
  }
  EXPECT_GT(outer, 500);
  EXPECT_GT(interior, 100);
  EXPECT_EQ(interior_taken, 0);
  std::printf("    sphere R = %.0f dx: %zu particles, %zu surface, %d outer layer\n", R,
              cells.size(), r.surface.size(), outer);
}

TEST(SurfaceParticles, Thresholds) {
  std::vector<Cell> cells;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) cells.emplace_back(i, j, k);
  // The mass-weighted centre of mass lies inside the support (< 2h): never above 2h.
  EXPECT_TRUE(extract(cells, 2.0, 0).surface.empty());
  // More neighbours required than any particle has (at most ~56 within 2.4 dx): all surface.
  EXPECT_EQ(extract(cells, 2.0, 1000).surface.size(), cells.size());
  // The neighbour criterion alone (com threshold at its maximum): corner particles have fewest
  // neighbours; with min_neighbours = 20 every corner is taken, the centre (all ~56) is not.
  const Result nb = extract(cells, 2.0, 20);
  EXPECT_TRUE(nb.surface.count({0, 0, 0}));
  EXPECT_TRUE(nb.surface.count({7, 7, 7}));
  EXPECT_FALSE(nb.surface.count({4, 4, 4}));
  // An isolated particle is surface under the defaults (no neighbours).
  cells.emplace_back(40, 40, 40);
  EXPECT_TRUE(extract(cells).surface.count({40, 40, 40}));
}
