// Free fall: pressure and viscosity forces cancel pair by pair (both are antisymmetric in i, j),
// so a blob's centre of mass accelerates at exactly g whatever happens inside it.
#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

using namespace sph;

TEST(FreeFall, CentreOfMassAcceleratesAtExactlyG) {
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/validation/free_fall.toml";
  SceneConfig cfg = loadScene(path, {"output.interval=0", "time.end=0.2"});
  const double g = cfg.gravity[2];
  Scene scene = buildScene(cfg);
  ASSERT_EQ(scene.n_boundary, 0u);
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  // The discrete centre-of-mass path of symplectic Euler: v_k = g t_k, z_k = z_{k-1} + dt_k v_k.
  auto com = [&](double& z, double& vz) {
    const ParticleStore s = sim.snapshot();
    double m = 0, zm = 0, vm = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      m += s.mass[i];
      zm += double(s.mass[i]) * s.z[i];
      vm += double(s.mass[i]) * s.vz[i];
    }
    z = zm / m;
    vz = vm / m;
  };
  double z0, v0;
  com(z0, v0);
  ASSERT_EQ(v0, 0.0);
  double z_expected = z0;
  double worst_v = 0;
  while (sim.time() < cfg.end_time) {
    sim.step();
    z_expected += sim.lastDt() * (g * sim.time());
    if (sim.stepCount() % 20) continue;
    double z, vz;
    com(z, vz);
    worst_v = std::max(worst_v, std::abs(vz - g * sim.time()) / std::abs(g * sim.time()));
  }
  double z, vz;
  com(z, vz);
  // float32 particle state: rounding of the per-particle sums, about 1e-6 relative.
  EXPECT_LT(worst_v, 2e-5) << "centre-of-mass velocity relative to g t";
  EXPECT_NEAR(z, z_expected, 1e-5 * std::abs(z_expected - z0) + 1e-6);
  EXPECT_NEAR(z - z0, 0.5 * g * sim.time() * sim.time(), 0.01 * std::abs(z - z0))
      << "and the fall matches g t^2 / 2 to the time-step error";
  std::printf("    free fall: %lld steps to t = %.3f s, max |v - g t| / |g t| = %.2e, "
              "z - z0 = %.6f m (g t^2/2 = %.6f m)\n",
              sim.stepCount(), sim.time(), worst_v, z - z0, 0.5 * g * sim.time() * sim.time());
}
