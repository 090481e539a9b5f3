// sph.shifting = "fickian" (kernels/shifting.cuh) on water at rest: a still tank stays still with
// the shift on, as it does without: no particle moves further, the level does not rise and the
// density stays at the hydrostatic one. (Its effect on a stirred pool is WaterJet.*.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

using namespace sph;

namespace {

struct StillTank {
  double max_move = 0;   // largest fluid displacement from the start (m)
  double max_speed = 0;  // largest fluid speed at the end (m/s)
  double top = 0;        // highest fluid particle at the end (m)
  double rho_max_dev = 0;  // max |rho - rho0| / rho0 below the top two layers, at the end
};

StillTank runStillTank(bool shifting) {
  std::vector<std::string> set{"output.interval=0"};
  if (shifting) set.push_back("sph.shifting=\"fickian\"");
  const SceneConfig cfg = parseScene(R"(
[scene]
name = "still_tank"
[domain]
min = [-0.05, -0.05, -0.05]
max = [0.15, 0.15, 0.2]
[particles]
spacing = 0.01
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.08]
[container]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.15]
[physics]
viscosity_alpha = 0.1
[time]
end = 0.25
)",
                                     "still_tank.toml", set);
  Scene scene = buildScene(cfg);
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  const ParticleStore s0 = sim.snapshot();
  std::vector<float> x0(s0.size()), y0(s0.size()), z0(s0.size());  // by id
  for (std::size_t i = 0; i < s0.size(); ++i)
    x0.at(s0.id[i]) = s0.x[i], y0.at(s0.id[i]) = s0.y[i], z0.at(s0.id[i]) = s0.z[i];
  while (sim.time() < cfg.end_time) sim.step();
  const ParticleStore s = sim.snapshot();
  StillTank r;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kFluid) continue;
    const uint32_t id = s.id[i];
    const double dx = s.x[i] - x0[id], dy = s.y[i] - y0[id], dz = s.z[i] - z0[id];
    r.max_move = std::max(r.max_move, std::sqrt(dx * dx + dy * dy + dz * dz));
    r.max_speed = std::max(r.max_speed, double(std::sqrt(s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] +
                                                         s.vz[i] * s.vz[i])));
    r.top = std::max(r.top, double(s.z[i]));
    if (s.z[i] < 0.08 - 2.5 * cfg.spacing)
      r.rho_max_dev = std::max(r.rho_max_dev, std::abs(s.rho[i] / cfg.rest_density - 1));
  }
  return r;
}

}  // namespace

TEST(Shifting, StillTankStaysStill) {
  const StillTank off = runStillTank(false), on = runStillTank(true);
  std::printf("    still tank after 0.25 s, shifting off / fickian: max displacement %.3g / %.3g m, "
              "max speed %.3g / %.3g m/s, top %.4f / %.4f m, max |rho/rho0 - 1| below the top "
              "%.3g / %.3g\n",
              off.max_move, on.max_move, off.max_speed, on.max_speed, off.top, on.top,
              off.rho_max_dev, on.rho_max_dev);
  const double dx = 0.01;
  // The start-up settling (the walls' lattice meets the fluid's) is the same with the shift on:
  // the top layers sag by about a quarter spacing, and nothing drifts further than without.
  EXPECT_LT(on.max_move, 0.4 * dx);
  EXPECT_LT(on.max_move, off.max_move + 0.05 * dx);
  EXPECT_LT(on.max_speed, std::max(1.5 * off.max_speed, 0.01));
  EXPECT_LT(on.top, off.top + 0.05 * dx) << "the shift must not lift the free surface";
  EXPECT_LT(on.rho_max_dev, std::max(1.5 * off.rho_max_dev, 0.002));
}
