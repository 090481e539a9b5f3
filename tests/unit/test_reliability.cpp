// Issue 17 (reliability, round two), the parts below the command line: scene.name rules, scene
// size limits, fluid inside walls or obstacles, h_factor neighbours, the time-step and
// domain-exit messages for the step loop, the restart hint, the summary of a restarted run, the
// whole-run energy drift and which output files are ours (--overwrite).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "app/run_control.h"
#include "app/run_messages.h"
#include "core/config.h"
#include "core/run_checks.h"
#include "core/schema.h"
#include "core/scene.h"
#include "io/checkpoint.h"
#include "io/output_files.h"

namespace fs = std::filesystem;
using namespace sph;

namespace {

const std::string kDamBreak = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";

const char* kBase = R"(
[domain]
min = [0, 0, 0]
max = [1, 1, 1]
[particles]
spacing = 0.05
[[fluid]]
min = [0.1, 0.1, 0.1]
max = [0.5, 0.5, 0.5]
)";

std::string errorOf(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    parseScene(text, "t.toml", sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "sph_rel_XXXXXX").string();
    path = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

}  // namespace

TEST(SceneName, OnePathComponentOfSafeCharacters) {
  for (const char* bad : {"../../x", "a/b", "", ".hidden", "..", "-rf", "two\nlines", "tab\there",
                          "sp ace"}) {
    const std::string msg = errorOf(kBase, {std::string("scene.name=") + schema::quoteString(bad)});
    EXPECT_NE(msg.find("scene.name"), std::string::npos) << "'" << bad << "': " << msg;
  }
  EXPECT_NE(errorOf(kBase, {"scene.name=\"" + std::string(65, 'a') + "\""}).find("64"),
            std::string::npos);
  EXPECT_EQ(errorOf(kBase, {"scene.name=\"dam_break-2.v1\""}), "");
  // The default, from the file stem, is made valid rather than refused.
  EXPECT_EQ(parseScene(kBase, "/tmp/my scene.toml").name, "my_scene");
  EXPECT_EQ(parseScene(kBase, "/tmp/.x.toml").name, "scene_.x");
}

TEST(SceneLimits, CountsAndSizeAreRefusedWithTheLimit) {
  std::string many = kBase;
  for (std::size_t i = 0; i < kMaxFluidBoxes; ++i) many += "[[fluid]]\nmin = [0.6, 0.6, 0.6]\nmax = [0.7, 0.7, 0.7]\n";
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = errorOf(many);
  EXPECT_NE(msg.find("4097 [[fluid]] boxes, more than the limit of 4096"), std::string::npos) << msg;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);

  std::string probes = kBase;
  for (std::size_t i = 0; i <= kMaxProbes; ++i)
    probes += "[[probe]]\nname = \"p" + std::to_string(i) + "\"\nposition = [0.2, 0.2, 0.2]\n";
  EXPECT_NE(errorOf(probes).find("more than the limit of 4096"), std::string::npos);

  std::string obstacles = kBase;
  for (int i = 0; i < 16; ++i) obstacles += "[[obstacle]]\nmin = [0.8, 0.8, 0.8]\nmax = [0.9, 0.9, 0.9]\n";
  EXPECT_NE(errorOf(obstacles).find("16 [[obstacle]] boxes, more than the limit of 15"),
            std::string::npos);

  const std::string huge(kMaxSceneFileBytes + 1, '#');
  EXPECT_NE(errorOf(huge).find("limit of 16 MiB"), std::string::npos);
  TempDir dir;
  const std::string path = (dir.path / "big.toml").string();
  std::ofstream(path) << std::string(kMaxSceneFileBytes + 10, '\n');
  try {
    loadScene(path);
    ADD_FAILURE() << "a scene file over the limit was read";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("big.toml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("16 MiB"), std::string::npos) << e.what();
  }
}

// Thousands of disjoint boxes: the overlap test per lattice point looks only at the boxes that
// overlap its own, so building the scene is quick (it used to test every earlier box).
TEST(SceneLimits, ManyFluidBoxesBuildQuickly) {
  std::string text = R"(
[domain]
min = [0, 0, 0]
max = [1.7, 1.7, 0.2]
[particles]
spacing = 0.01
)";
  for (int i = 0; i < 64; ++i)
    for (int j = 0; j < 64; ++j)
      text += fmt::format("[[fluid]]\nmin = [{}, {}, 0.0]\nmax = [{}, {}, 0.04]\n", 0.025 * i,
                          0.025 * j, 0.025 * i + 0.02, 0.025 * j + 0.02);
  const auto t0 = std::chrono::steady_clock::now();
  const Scene sc = buildScene(parseScene(text, "many.toml"));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(sc.n_fluid, 4096u * 2 * 2 * 4);
  EXPECT_LT(s, 5.0);
}

TEST(FluidPlacement, FluidInContainerWallsNamesTheBoxes) {
  const std::string tank = std::string(kBase) +
                           "[container]\nmin = [0.1, 0.1, 0.1]\nmax = [0.9, 0.9, 0.9]\n"
                           "open_top = false\n";
  EXPECT_EQ(errorOf(tank), "");
  std::string msg = errorOf(tank, {"fluid[0].min=[0.0, 0.1, 0.1]"});
  EXPECT_NE(msg.find("fluid[0].min"), std::string::npos) << msg;
  EXPECT_NE(msg.find("container's walls"), std::string::npos) << msg;
  EXPECT_NE(msg.find("axis x"), std::string::npos) << msg;
  msg = errorOf(tank, {"fluid[0].max=[0.5, 0.5, 0.95]"});  // into the closed lid
  EXPECT_NE(msg.find("fluid[0].max"), std::string::npos) << msg;
  // An open top has no lid: fluid above the tank is not behind a wall.
  EXPECT_EQ(errorOf(tank, {"fluid[0].max=[0.5, 0.5, 0.95]", "container.open_top=true"}), "");
  // Fluid wholly outside the walls is not behind them either.
  EXPECT_EQ(errorOf(std::string(kBase) + "[container]\nmin = [0.7, 0.7, 0.7]\nmax = [0.9, 0.9, 0.9]\n"), "");
}

TEST(FluidPlacement, FluidInsideAnObstacleNamesTheBoxes) {
  const std::string text = std::string(kBase) +
                           "[[fluid]]\nmin = [0.62, 0.62, 0.62]\nmax = [0.78, 0.78, 0.78]\n"
                           "[[obstacle]]\nmin = [0.6, 0.6, 0.6]\nmax = [0.8, 0.8, 0.8]\n";
  const std::string msg = errorOf(text);
  EXPECT_NE(msg.find("fluid[1]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("obstacle[0]"), std::string::npos) << msg;
  // Partly covering an obstacle is fine: the water fills around it.
  EXPECT_EQ(errorOf(std::string(kBase) + "[[obstacle]]\nmin = [0.2, 0.2, 0.1]\nmax = [0.3, 0.3, 0.3]\n"), "");
  // A box left without particles by earlier boxes is named too.
  const std::string dup = std::string(kBase) + "[[fluid]]\nmin = [0.2, 0.2, 0.2]\nmax = [0.4, 0.4, 0.4]\n";
  try {
    buildScene(parseScene(dup, "dup.toml"));
    ADD_FAILURE() << "a fluid box without particles was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fluid[1] holds no particle"), std::string::npos) << e.what();
  }
}

TEST(HFactor, TooFewNeighboursIsRefusedWithTheNumber) {
  EXPECT_EQ(latticeNeighbours(1.2), 56);
  EXPECT_EQ(latticeNeighbours(0.5), 0);
  EXPECT_EQ(latticeNeighbours(0.75), 18);
  const std::string msg = errorOf(kBase, {"sph.h_factor=0.5"});
  EXPECT_NE(msg.find("sph.h_factor"), std::string::npos) << msg;
  EXPECT_NE(msg.find("0 neighbour(s)"), std::string::npos) << msg;
  EXPECT_NE(errorOf(kBase, {"sph.h_factor=0.7"}).find("6 neighbour(s)"), std::string::npos);
  EXPECT_EQ(errorOf(kBase, {"sph.h_factor=0.75"}), "");
}

TEST(TimeStep, UnderflowAndAbsurdStepCountsAreErrors) {
  EXPECT_EQ(timeAdvanceProblem(0.5, 1e-4, 1.0, 10, 0, ""), "");
  const std::string zero = timeAdvanceProblem(0.5, 0.0, 1.0, 42, 0, "time.dt_max = 0 s");
  EXPECT_NE(zero.find("step 42"), std::string::npos) << zero;
  EXPECT_NE(zero.find("time.dt_max = 0 s"), std::string::npos) << zero;
  const std::string under = timeAdvanceProblem(1.0, 1e-20, 2.0, 7, 0, "");
  EXPECT_NE(under.find("does not advance time"), std::string::npos) << under;
  EXPECT_NE(timeAdvanceProblem(0.0, 1e-12, 1.0, 0, 0, "").find("more steps"), std::string::npos);
  EXPECT_EQ(timeAdvanceProblem(0.0, 1e-12, 1.0, 0, 100, ""), "");  // bounded by time.max_steps
  EXPECT_NE(timeAdvanceProblem(0.0, std::nan(""), 1.0, 0, 0, "").find("not a positive"),
            std::string::npos);
  EXPECT_THROW(checkTimeAdvances(1.0, 1e-20, 2.0, 7, 0, ""), TimeStepError);
  EXPECT_NO_THROW(checkTimeAdvances(0.5, 1e-4, 1.0, 10, 0, ""));
}

TEST(DomainExit, NamesParticleFaceAndWhatToChange) {
  const SceneConfig cfg = parseScene(kBase, "t.toml");
  const double pos[3] = {0.5, 0.5, 1.2}, vel[3] = {0, 0, 4};
  const std::string m = domainExitMessage(cfg, 123, pos, vel, 900, 0.45);
  EXPECT_NE(m.find("fluid particle 123"), std::string::npos) << m;
  EXPECT_NE(m.find("step 900"), std::string::npos) << m;
  EXPECT_NE(m.find("z = max face"), std::string::npos) << m;
  EXPECT_NE(m.find("domain.max[2] = 1 m to about 1.45 m"), std::string::npos) << m;
  EXPECT_NE(m.find("domain.outflow = \"remove\""), std::string::npos) << m;
  EXPECT_NE(m.find("domain.outflow = \"stop\""), std::string::npos) << m;
}

// Checkpoints of older builds restart: the keys added since (config.h: legacy_hash) are left
// out of the restart hash while they hold their defaults. f050b69bcaf0e83d is the scene hash a
// build of 8e53b7f (checkpoint format 4) wrote into the checkpoints of configs/dam_break.toml;
// a change of any key's name, description or range in the scene's sections changes it too, and
// then old checkpoints are refused (run_control.cpp).
TEST(RestartHash, OlderCheckpointsOfTheSameSceneStillMatch) {
  EXPECT_EQ(app::restartSceneHash(loadScene(kDamBreak)), "f050b69bcaf0e83d");
  // The added keys count as soon as a scene sets them.
  for (const char* set : {"sph.density=\"continuity\"", "domain.outflow=\"remove\"",
                          "sph.density_diffusion_coefficient=0.2"})
    EXPECT_NE(app::restartSceneHash(loadScene(kDamBreak, {set})), "f050b69bcaf0e83d") << set;
  // Catalyst pipelines only look at the state: a restart may add, change or drop them.
  const std::string script = std::string(SPH_SOURCE_DIR) + "/configs/catalyst/particles_vtp.py";
  EXPECT_EQ(app::restartSceneHash(loadScene(
                kDamBreak, {"catalyst.scripts=[\"" + script + "\"]", "catalyst.interval=7"})),
            "f050b69bcaf0e83d");
}

// The hint after a stop must be a command that works: OUT/scene.toml holds the --set
// overrides, so its scene hash is the checkpoint's.
TEST(RestartHint, TheResolvedSceneMatchesTheCheckpointHash) {
  const std::vector<std::string> sets{"particles.spacing=0.05", "physics.viscosity_alpha=0.05",
                                      "fluid[0].velocity=[0.5,0,0]", "time.max_steps=7"};
  const SceneConfig cfg = loadScene(kDamBreak, sets);
  TempDir dir;
  const std::string out = (dir.path / "o u t").string();
  fs::create_directories(out);
  std::ofstream(out + "/scene.toml") << resolvedSceneToml(cfg);
  EXPECT_EQ(app::restartSceneHash(loadScene(out + "/scene.toml")), app::restartSceneHash(cfg));
  EXPECT_NE(app::restartSceneHash(loadScene(kDamBreak)), app::restartSceneHash(cfg));
  EXPECT_EQ(app::restartCommand(out),
            "sph run '" + out + "/scene.toml' --out '" + out + "' --restart latest");
  EXPECT_EQ(app::restartCommand("out/dam"), "sph run out/dam/scene.toml --out out/dam --restart latest");
  EXPECT_EQ(app::shellQuote("it's"), "'it'\\''s'");
}

TEST(RunSummary, ARestartCountsFromStepZeroAndSaysWhatItDid) {
  app::RunTotals t;
  t.first_step = 400;
  t.last_step = 1000;
  t.end_time = 0.5;
  t.wall = 2.0;
  t.particles = 1000;
  t.outputs_total = 26;
  t.outputs_before = 11;
  t.out = "out/x";
  const std::string m = app::runDoneMessage(t);
  EXPECT_NE(m.find("done: 1000 steps to t = 0.5000 s (this run: 600 steps from step 400)"),
            std::string::npos) << m;
  EXPECT_NE(m.find("300.0 steps/s"), std::string::npos) << m;
  EXPECT_NE(m.find("26 output steps in out/x/series.xdmf (15 written by this run)"),
            std::string::npos) << m;
  t.first_step = 0, t.outputs_before = 0;
  EXPECT_EQ(app::runDoneMessage(t).find("this run"), std::string::npos);
}

TEST(EnergyDrift, OverTheWholeRun) {
  EXPECT_DOUBLE_EQ(app::wholeRunEnergyDrift(10.0, -110.0, -90.0), 0.1);
  EXPECT_TRUE(std::isnan(app::wholeRunEnergyDrift(std::nan(""), std::nan(""), 1.0)));
  EXPECT_EQ(app::wholeRunEnergyDrift(0.0, 0.0, 1.0), 0.0);
}

TEST(OutputFiles, OnlyFilesSphWroteAreOurs) {
  TempDir dir;
  const std::string d = dir.path.string();
  std::ofstream(d + "/scene.toml") << "[scene]\nname = \"mine\"\n";
  std::ofstream(d + "/resolved.toml") << "# Resolved sph scene: every key\n";
  EXPECT_TRUE(isOutputFileName("scene.toml"));
  EXPECT_TRUE(isOutputFileName("step_000001.h5"));
  EXPECT_FALSE(isOutputFileName("notes.txt"));
  EXPECT_FALSE(notOurFileReason(d + "/scene.toml", true).empty());
  fs::rename(d + "/resolved.toml", d + "/scene.toml");
  EXPECT_EQ(notOurFileReason(d + "/scene.toml", true), "");
  // Without the marker no text file is ours, whatever it looks like.
  EXPECT_NE(notOurFileReason(d + "/scene.toml", false).find(kOutputMarker), std::string::npos);
  std::ofstream(d + "/step_000000.h5") << "not hdf5";
  EXPECT_FALSE(notOurFileReason(d + "/step_000000.h5", true).empty());
  CheckpointState st;
  st.step = 1;
  writeCheckpoint(d + "/checkpoint_00000001.h5", st);
  EXPECT_TRUE(isSphHdf5File(d + "/checkpoint_00000001.h5"));
  EXPECT_EQ(notOurFileReason(d + "/checkpoint_00000001.h5", false), "");
}

// The new checks (names, placement, neighbours, limits) accept every scene we ship.
TEST(SceneLimits, EveryShippedSceneStillValidates) {
  int scenes = 0;
  for (const auto& e : fs::recursive_directory_iterator(std::string(SPH_SOURCE_DIR) + "/configs")) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".toml") continue;
    std::ifstream in(e.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find("[[case]]") != std::string::npos) continue;  // a sph validate suite
    EXPECT_NO_THROW(loadScene(e.path().string())) << e.path();
    ++scenes;
  }
  EXPECT_GE(scenes, 10);
}
