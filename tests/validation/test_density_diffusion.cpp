// Water at rest with the continuity density (sph.density = "continuity") and each density
// diffusion term: the coarse hydrostatic tank (configs/validation/hydrostatic_tank.toml at
// dx = 2 cm, 250 fluid particles) must stay still, keep its hydrostatic pressure and stay in the
// tank; the diffusion must damp the acoustic noise that the continuity density alone keeps.
// Measured (CPU, this scene): max speed after 0.1 s 0.071 m/s with the summation density, 0.046
// with continuity alone, 0.023 with Molteni's and 0.021 with Fourtakas's term (0.0066 at the
// end); advancing rho with the start-of-step velocities instead (forward Euler on the acoustic
// mode, see kernels/density_rate.cuh) reached 1.1 m/s.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "../common/layer_averages.h"
#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

using namespace sph;

namespace {

struct StillTank {
  double max_speed = 0;      // m/s, over every step after the first 0.1 s
  double end_speed = 0;      // m/s, at the end
  double worst_pressure = 0; // max |p - rho0 g (H - z)| / (rho0 g (H - z)) over the layers below
                             // the surface layer, time-averaged over the last 40%
  double top = 0;            // m, highest fluid particle at the end, above the floor
};

StillTank runTank(const std::string& density, const std::string& diffusion) {
  const std::string path =
      std::string(SPH_SOURCE_DIR) + "/configs/validation/hydrostatic_tank.toml";
  const SceneConfig cfg = loadScene(
      path, {"output.interval=0", "particles.spacing=0.02", "time.end=0.5",
             "sph.density=\"" + density + "\"", "sph.density_diffusion=\"" + diffusion + "\""});
  const double H = cfg.fluids[0].box.max[2] - cfg.fluids[0].box.min[2];
  const double z0 = cfg.fluids[0].box.min[2], dx = cfg.spacing, rho0 = cfg.rest_density;
  const double g = -cfg.gravity[2];
  Simulation sim(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  test_support::LayerAverages avg{z0, dx, {}, {}};
  StillTank out;
  while (sim.time() < cfg.end_time) {
    sim.step();
    if (sim.time() > 0.1) out.max_speed = std::max(out.max_speed, double(sim.lastStatus().max_speed));
    if (sim.time() >= 0.6 * cfg.end_time && sim.stepCount() % 10 == 0) avg.add(sim.snapshot());
  }
  out.end_speed = sim.lastStatus().max_speed;
  const double surface_layer = 4.0 * cfg.h_factor * dx;
  for (const auto& [layer, acc] : avg.pressure) {
    const double z = avg.meanZ(layer);
    if (layer < 0 || H - (z - z0) < surface_layer) continue;
    const double ref = rho0 * g * (H - (z - z0));
    out.worst_pressure = std::max(out.worst_pressure, std::fabs(acc.first / acc.second - ref) / ref);
  }
  const ParticleStore s = sim.snapshot();
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.kind[i] == kFluid) out.top = std::max(out.top, double(s.z[i]) - z0);
  return out;
}

}  // namespace

TEST(DensityDiffusion, StillTankStaysStill) {
  const StillTank sum = runTank("summation", "none");
  std::printf("    summation: max speed %.4f m/s (end %.4f), pressure within %.2f%%, top %.4f m\n",
              sum.max_speed, sum.end_speed, 100 * sum.worst_pressure, sum.top);
  const StillTank plain = runTank("continuity", "none");
  std::printf("    continuity: max speed %.4f m/s (end %.4f), pressure within %.2f%%, top %.4f m\n",
              plain.max_speed, plain.end_speed, 100 * plain.worst_pressure, plain.top);
  EXPECT_LT(plain.max_speed, 0.1) << "the continuity density alone must stay stable";
  for (const char* diffusion : {"molteni", "fourtakas"}) {
    SCOPED_TRACE(std::string("continuity, ") + diffusion);
    const StillTank t = runTank("continuity", diffusion);
    std::printf("    continuity + %s: max speed %.4f m/s (end %.4f), pressure within %.2f%%, top "
                "%.4f m\n",
                diffusion, t.max_speed, t.end_speed, 100 * t.worst_pressure, t.top);
    // Still: speeds of about 1% of sqrt(2 g H) = 2 m/s, half those without diffusion.
    EXPECT_LT(t.max_speed, 0.035);
    EXPECT_LT(t.max_speed, 0.75 * plain.max_speed);
    EXPECT_LT(t.worst_pressure, 0.05) << "hydrostatic below the surface layer";
    EXPECT_LT(t.top, 0.2) << "water at rest must not rise";
    if (std::string(diffusion) == "fourtakas") {
      EXPECT_LT(t.end_speed, 0.015);
    }
  }
}
