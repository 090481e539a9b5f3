// Dam break stability: a few hundred steps of the paper's scene (coarse) with no NaN, no
// particle outside the container, and the water front actually moving.
#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

#include "../common/dam_break_run.h"

using namespace sph;

TEST(DamBreak, ThreeHundredStepsStayFiniteAndInside) {
  test_support::DamBreakRun r;
  ASSERT_NO_FATAL_FAILURE(test_support::runDamBreakChecked({}, 300, r));
  Simulation& sim = *r.sim;
  const double front = r.front, front0 = r.front0;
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
