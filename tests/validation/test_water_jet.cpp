// Water jets (the paper's second scene, at CI size on the CPU backend): the emitted mass against
// the nozzle's lattice and rho0 Q t, the water level of a basin filled by a vertical jet against
// h(t) = Q t / A (less what is still in the air), and the impact point of a horizontal jet
// against the ballistic range.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

using namespace sph;

namespace {

constexpr double kG = 9.81;

// A vertical jet (9 lattice points, 1 m/s) from 0.15 m into a 0.1 x 0.1 m basin (walls only:
// the jet brings all the water), for 0.9 s; then the pool settles.
std::string basinScene() {
  return R"(
[scene]
name = "jet_basin"
[domain]
min = [-0.04, -0.04, -0.04]
max = [0.14, 0.14, 0.3]
[particles]
spacing = 0.01
[container]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.2]
[[emitter]]
position = [0.05, 0.05, 0.15]
direction = [0.0, 0.0, -1.0]
radius = 0.015
volume_flow_rate = 0.0009
stop = 0.9
[time]
end = 1.3
[output]
interval = 0
)";
}

// Time for a particle leaving downwards at U to fall H.
double fallTime(double U, double H) { return (std::sqrt(U * U + 2 * kG * H) - U) / kG; }

}  // namespace

TEST(WaterJet, EmittedMassAndBasinLevel) {
  const SceneConfig cfg = parseScene(basinScene(), "jet_basin.toml");
  Scene scene = buildScene(cfg);
  const NozzleLattice L = scene.nozzles[0];
  const Emitter& e = cfg.emitters[0];
  ASSERT_EQ(L.perLayer(), 9u);  // radius 1.5 dx: the 3 x 3 square of the lattice
  const double dx = cfg.spacing, Q = L.volume_flow_rate, U = L.speed;
  ASSERT_NEAR(Q, 0.0009, 1e-12);
  const double A = 0.1 * 0.1, rho0 = cfg.rest_density, m = scene.fluid_mass;
  const double z_n = e.position[2];
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  int level_samples = 0, filling_samples = 0;
  double worst_level = 0, worst_mass = 0;
  const std::vector<double> checks{0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3};
  std::size_t next = 0;
  while (next < checks.size()) {
    const double t_emit = sim.time();  // the step's emission time (its start)
    sim.step();
    if (sim.time() < checks[next]) continue;
    ++next;
    const ParticleStore s = sim.snapshot();
    // The mass: exactly the nozzle's lattice points times the layers due by the step's start.
    const long long layers = layersBy(e, L, t_emit);
    std::vector<double> pool_z;
    std::size_t fluid = 0;
    double mass = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s.kind[i] != kFluid) continue;
      ++fluid;
      mass += s.mass[i];
      // The pool: fluid inside the basin and not falling in the jet (the column above the
      // surface moves at >= U; water in the basin far slower).
      const bool in_basin = s.x[i] > 0 && s.x[i] < 0.1 && s.y[i] > 0 && s.y[i] < 0.1 && s.z[i] < 0.2;
      if (in_basin && s.vz[i] > -0.5 * U) pool_z.push_back(s.z[i]);
    }
    ASSERT_EQ(fluid, std::size_t(layers) * L.perLayer()) << "t = " << sim.time();
    ASSERT_EQ(fluid, sim.emittedCount());
    // Mass against rho0 Q t: within the last layer (emitted at t_k <= t) and the kernel sum's
    // lattice error m / (rho0 dx^3) - 1 (core/emitters.h).
    const double t_on = std::min(t_emit, e.stop);
    const double expect = rho0 * Q * t_on * (m / (rho0 * dx * dx * dx));
    const double layer_mass = m * double(L.perLayer());
    EXPECT_LE(std::abs(mass - expect), layer_mass * 1.0001) << "t = " << sim.time();
    worst_mass = std::max(worst_mass, std::abs(mass / (rho0 * Q * t_on) - 1));
    // The level from the positions: for water at rest on the lattice, layers at (k + 1/2) dx
    // give a median z of h / 2; the median ignores splashes and the few particles in the crater.
    std::sort(pool_z.begin(), pool_z.end());
    const double h_meas = pool_z.empty() ? 0 : 2.0 * pool_z[pool_z.size() / 2];
    // Model: what left the nozzle, less the column still falling from the nozzle to the surface
    // (Q times the fall time), over the basin's area; solved by fixed-point iteration.
    double h = 0;
    const double V = Q * t_on;
    const bool flowing = t_emit < e.stop;
    for (int it = 0; it < 50; ++it)
      h = (V - (flowing ? Q * fallTime(U, z_n - h) : 0.0)) / A;
    const double rel = std::abs(h_meas - h) / h;
    std::printf("    t = %.3f s: %zu fluid (%lld layers), mass %.4f kg vs rho0 Q t %.4f kg; level "
                "%.4f m, model %.4f m (%+.2f%%)\n",
                sim.time(), fluid, layers, mass, rho0 * Q * t_on, h_meas, h,
                100 * (h_meas - h) / h);
    if (sim.time() >= 0.6 && flowing) {
      // Filling, more than 4 spacings deep: the pool under the jet holds air pockets and its
      // particles are disordered, which at rest density take more room than the lattice (the
      // summation density counts close pairs more): measured 9-13% high at this resolution.
      EXPECT_LT(rel, 0.15) << "t = " << sim.time() << ": level " << h_meas << " m, model " << h;
      ++filling_samples;
    }
    if (sim.time() >= e.stop + 0.2) {
      // The jet has stopped and landed, and the pool has settled back onto the walls' lattice.
      EXPECT_LT(rel, 0.02) << "t = " << sim.time() << ": level " << h_meas << " m, model " << h;
      worst_level = std::max(worst_level, rel);
      ++level_samples;
    }
  }
  EXPECT_EQ(filling_samples, 4);
  EXPECT_EQ(level_samples, 3);
  std::printf("    basin: worst settled level error %.2f%%, worst |mass / (rho0 Q t) - 1| %.2f%%\n",
              100 * worst_level, 100 * worst_mass);
}

TEST(WaterJet, HorizontalJetLandsAtTheBallisticRange) {
  // A 2 x 2 jet at 1 m/s from 0.3 m above a floor slab; the particles fly free (no neighbours
  // close enough to build pressure), so each crosses the plane z_c just above the floor where
  // x_n + U sqrt(2 (z_0 - z_c) / g) says, z_0 its height at the nozzle. Fluid that leaves the
  // domain past the floor's end is removed (domain.outflow).
  const std::string text = R"(
[scene]
name = "jet_range"
[domain]
min = [0.0, 0.0, -0.05]
max = [0.5, 0.1, 0.4]
outflow = "remove"
[particles]
spacing = 0.01
[[obstacle]]
min = [0.0, 0.0, -0.03]
max = [0.5, 0.1, 0.0]
[[emitter]]
position = [0.02, 0.05, 0.3]
direction = [1.0, 0.0, 0.0]
radius = 0.01
speed = 1.0
[time]
end = 0.34
[output]
interval = 0
)";
  const SceneConfig cfg = parseScene(text, "jet_range.toml");
  Scene scene = buildScene(cfg);
  const NozzleLattice L = scene.nozzles[0];
  ASSERT_EQ(L.perLayer(), 4u);
  const uint32_t first_id = uint32_t(scene.particles.size());
  const double x_n = cfg.emitters[0].position[0], z_n = cfg.emitters[0].position[2];
  const double z_c = 2.5 * cfg.spacing;  // above the floor's reach (support 2.4 dx)
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  std::map<uint32_t, std::pair<float, float>> last;  // id -> (x, z) at the previous step
  std::map<uint32_t, double> crossed;                // id -> x where z crossed z_c downwards
  while (sim.time() < cfg.end_time) {
    sim.step();
    const ParticleStore s = sim.snapshot();
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s.kind[i] != kFluid || crossed.count(s.id[i])) continue;
      auto it = last.find(s.id[i]);
      if (it != last.end() && it->second.second >= z_c && s.z[i] < z_c) {
        const double f = (it->second.second - z_c) / (it->second.second - s.z[i]);
        crossed[s.id[i]] = it->second.first + f * (s.x[i] - it->second.first);
      }
      last[s.id[i]] = {s.x[i], s.z[i]};
    }
  }
  ASSERT_GE(crossed.size(), 4u * 8u) << "at least 8 layers reached the floor";
  // Per layer: the mean crossing against the ballistic one of its lattice points.
  std::map<std::size_t, std::pair<double, double>> layers;  // layer -> (sum measured, sum expected)
  double range_sum = 0, expect_sum = 0;
  for (const auto& [id, x] : crossed) {
    const std::size_t k = (id - first_id) / L.perLayer(), j = (id - first_id) % L.perLayer();
    const double z0 = z_n + L.offsets[j][1] * L.e2[2];
    const double expect = L.speed * std::sqrt(2 * (z0 - z_c) / kG);
    layers[k].first += x - x_n;
    layers[k].second += expect;
    range_sum += x - x_n;
    expect_sum += expect;
  }
  double err_worst = 0;
  std::string per_layer;
  for (const auto& [k, v] : layers) {
    const double err = v.first / v.second - 1;
    err_worst = std::max(err_worst, std::abs(err));
    per_layer += fmt::format(" {:+.2f}", 100 * err);
  }
  const double range = range_sum / double(crossed.size());
  const double ballistic = L.speed * std::sqrt(2 * (z_n - z_c) / kG);
  std::printf("    horizontal jet: %zu particles of %zu layers crossed z = %.3f m, mean range %.4f m, "
              "ballistic %.4f m (%+.3f%%); per layer (%%):%s; %llu removed at the domain's end\n",
              crossed.size(), layers.size(), z_c, range, ballistic,
              100 * (range - ballistic) / ballistic, per_layer.c_str(),
              (unsigned long long)sim.removedCount());
  EXPECT_LT(std::abs(range - ballistic) / ballistic, 0.02);
  EXPECT_LT(err_worst, 0.02);
  EXPECT_NEAR(range_sum / expect_sum, 1.0, 0.02);
}
