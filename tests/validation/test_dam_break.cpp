// Dam break stability: a few hundred steps of the paper's scene (coarse) with no NaN, no
// particle outside the container, and the water front actually moving.
#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

using namespace sph;

TEST(DamBreak, ThreeHundredStepsStayFiniteAndInside) {
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  SceneConfig cfg = loadScene(path, {"particles.spacing=0.04", "output.interval=0"});
  Scene scene = buildScene(cfg);
  const auto box = cfg.container;
  const double front0 = cfg.fluids[0].box.max[0];
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  for (int i = 0; i < 300; ++i) ASSERT_NO_THROW(sim.step()) << "step " << i;
  const ParticleStore s = sim.snapshot();
  double front = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kFluid) continue;
    for (float v : {s.x[i], s.y[i], s.z[i], s.vx[i], s.vy[i], s.vz[i], s.rho[i], s.p[i]})
      ASSERT_TRUE(std::isfinite(v)) << "particle id " << s.id[i];
    ASSERT_GT(s.x[i], box.min[0]) << "id " << s.id[i];
    ASSERT_LT(s.x[i], box.max[0]) << "id " << s.id[i];
    ASSERT_GT(s.y[i], box.min[1]) << "id " << s.id[i];
    ASSERT_LT(s.y[i], box.max[1]) << "id " << s.id[i];
    ASSERT_GT(s.z[i], box.min[2]) << "id " << s.id[i];
    front = std::max(front, double(s.x[i]));
  }
  EXPECT_GT(sim.time(), 0.05);
  EXPECT_GT(front, front0 + 0.05) << "the column must collapse and the front advance";
}

TEST(DamBreak, GuardReportsStepAndParticle) {
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  SceneConfig cfg = loadScene(path, {"particles.spacing=0.05", "output.interval=0",
                                     "container.open_top=true"});
  Scene scene = buildScene(cfg);
  // Particle 7 sits just under the domain's top and flies upwards: it leaves in step 1.
  scene.particles.z[7] = float(cfg.domain.max[2] - 1e-4);
  scene.particles.vz[7] = 10.0f;
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  try {
    sim.step();
    FAIL() << "escape not detected";
  } catch (const SimulationError& e) {
    EXPECT_EQ(e.step(), 1);
    EXPECT_EQ(e.particleId(), 7u);
    EXPECT_NE(std::string(e.what()).find("particle id 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("left the domain"), std::string::npos) << e.what();
  }
}
