// The estimate's particle counts against buildScene itself: the counts must be exact for every
// geometry buildScene handles (overlapping fluid blocks, obstacles inside the fluid, open and
// closed tanks, thin walls) and refuse what buildScene refuses, without building particles.
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "app/estimate.h"
#include "core/config.h"
#include "core/scene.h"

using sph::ConfigError;
using sph::SceneConfig;
using sph::app::countParticles;

namespace {

const char* kTank = R"(
[domain]
min = [-0.3, -0.3, -0.3]
max = [1.9, 0.9, 1.3]
[particles]
spacing = 0.05
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.6, 0.8]
[container]
min = [0.0, 0.0, 0.0]
max = [1.6, 0.6, 1.0]
open_top = false
)";

void expectExact(const std::string& text, const std::vector<std::string>& sets) {
  const SceneConfig cfg = sph::parseScene(text, "estimate_test.toml", sets);
  const sph::Scene sc = sph::buildScene(cfg);
  const auto c = countParticles(cfg);
  std::string what;
  for (const auto& s : sets) what += s + " ";
  EXPECT_EQ(c.fluid, sc.n_fluid) << what;
  EXPECT_EQ(c.wall, sc.n_boundary) << what;
  EXPECT_EQ(c.total(), sc.particles.size()) << what;
}

}  // namespace

TEST(Estimate, CountsEqualBuildSceneForTanks) {
  for (const char* dx : {"0.05", "0.04", "0.033", "0.021", "0.0173"})
    for (const char* top : {"true", "false"})
      for (const char* layers : {"0", "1", "3"})
        expectExact(kTank, {std::string("particles.spacing=") + dx,
                            std::string("container.open_top=") + top,
                            std::string("container.layers=") + layers});
}

TEST(Estimate, CountsEqualBuildSceneWithObstaclesAndOverlappingBlocks) {
  const std::string text = std::string(kTank) + R"(
[[fluid]]
min = [0.3, 0.1, 0.0]
max = [0.9, 0.5, 0.3]
velocity = [1.0, 0.0, 0.0]
[[fluid]]
min = [0.2, 0.2, 0.5]
max = [0.7, 0.4, 0.9]
[[obstacle]]
min = [0.1, 0.1, 0.1]
max = [0.25, 0.3, 0.35]
[[obstacle]]
min = [0.6, 0.0, 0.0]
max = [0.65, 0.6, 0.2]
)";
  for (const char* dx : {"0.05", "0.037", "0.025", "0.02"})
    for (const char* layers : {"0", "2"})
      expectExact(text, {std::string("particles.spacing=") + dx,
                         std::string("container.layers=") + layers});
}

TEST(Estimate, RefusesWhatBuildSceneRefuses) {
  // Walls outside the domain (below x, above the lid), and an obstacle that covers all fluid.
  const std::string covered = std::string(kTank) + "[[obstacle]]\nmin = [-0.01, -0.01, -0.01]\n"
                                                   "max = [0.41, 0.61, 0.81]\n";
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases{
      {kTank, {"domain.min=[-0.05,-0.3,-0.3]"}},
      {kTank, {"domain.max=[1.9,0.9,1.05]"}},
      {covered, {}}};
  for (const auto& [text, sets] : cases) {
    SceneConfig cfg;
    try {
      cfg = sph::parseScene(text, "estimate_test.toml", sets);
    } catch (const ConfigError&) {
      continue;  // refused by the scene's validation already, before either
    }
    EXPECT_THROW(sph::buildScene(cfg), ConfigError) << (sets.empty() ? "covered" : sets[0]);
    EXPECT_THROW(countParticles(cfg), ConfigError) << (sets.empty() ? "covered" : sets[0]);
  }
}

TEST(Estimate, RunFitsRefusesTheIdRangeAndMemoryWithFigures) {
  const SceneConfig cfg = sph::parseScene(kTank, "estimate_test.toml", {});
  sph::app::RunEstimate e = sph::app::estimateRun(cfg, 1, true);
  EXPECT_EQ(e.counts.total(), sph::buildScene(cfg).particles.size());
  EXPECT_GT(e.device_bytes, 100 * e.counts.total());
  sph::app::MemoryLimits lim;
  EXPECT_NO_THROW(sph::app::checkRunFits(e, lim, "tank.toml"));  // nothing known: nothing refused
  lim.device_free = e.device_bytes - 1;
  try {
    sph::app::checkRunFits(e, lim, "tank.toml");
    ADD_FAILURE() << "a device one byte too small was accepted";
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("device memory"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find("tank.toml"), std::string::npos) << err.what();
  }
  lim.device_free = 0;
  lim.host_available = e.host_bytes() * 2 - 1;
  lim.ranks_per_node = 2;
  EXPECT_THROW(sph::app::checkRunFits(e, lim, "tank.toml"), ConfigError);
  lim.host_available = e.host_bytes() * 2;
  EXPECT_NO_THROW(sph::app::checkRunFits(e, lim, "tank.toml"));
  e.counts.fluid = 5000000000ull;  // past 2^32 - 1 ids
  lim = {};
  try {
    sph::app::checkRunFits(e, lim, "tank.toml");
    ADD_FAILURE() << "5e9 particles were accepted";
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("32-bit particle id range"), std::string::npos) << err.what();
  }
}
