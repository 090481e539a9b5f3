// Scene config: parsing, defaults, error messages, --set overrides, resolved TOML round trip.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/schema.h"
#include "core/scene.h"

namespace {

using sph::ConfigError;
using sph::parseScene;
using sph::SceneConfig;

const std::string kMinimal = R"(
[domain]
min = [0, 0, 0]
max = [1, 1, 1]

[particles]
spacing = 0.05

[[fluid]]
min = [0, 0, 0]
max = [0.5, 0.5, 0.5]
)";

// The error message of parsing `text` (fails the test when it parses).
std::string errorOf(const std::string& text, const std::vector<std::string>& overrides = {},
                    const std::string& path = "configs/x.toml") {
  try {
    parseScene(text, path, overrides);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError for:\n" << text;
  return "";
}

#define EXPECT_CONTAINS(haystack, needle)                          \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) \
      << "message: " << (haystack) << "\nexpected to contain: " << (needle)

void expectSameConfig(const SceneConfig& a, const SceneConfig& b) {
  auto box = [](const sph::BoxRegion& x, const sph::BoxRegion& y) {
    EXPECT_EQ(x.min, y.min);
    EXPECT_EQ(x.max, y.max);
  };
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.description, b.description);
  box(a.domain, b.domain);
  EXPECT_EQ(a.spacing, b.spacing);
  ASSERT_EQ(a.fluids.size(), b.fluids.size());
  for (std::size_t i = 0; i < a.fluids.size(); ++i) {
    box(a.fluids[i].box, b.fluids[i].box);
    EXPECT_EQ(a.fluids[i].velocity, b.fluids[i].velocity);
  }
  EXPECT_EQ(a.has_container, b.has_container);
  box(a.container, b.container);
  EXPECT_EQ(a.container_open_top, b.container_open_top);
  EXPECT_EQ(a.container_layers, b.container_layers);
  ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
  for (std::size_t i = 0; i < a.obstacles.size(); ++i) box(a.obstacles[i].box, b.obstacles[i].box);
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.rest_density, b.rest_density);
  EXPECT_EQ(a.viscosity_alpha, b.viscosity_alpha);
  EXPECT_EQ(a.kernel, b.kernel);
  EXPECT_EQ(a.h_factor, b.h_factor);
  EXPECT_EQ(a.max_block_particles, b.max_block_particles);
  EXPECT_EQ(a.solver, b.solver);
  EXPECT_EQ(a.max_speed, b.max_speed);
  EXPECT_EQ(a.sound_speed_factor, b.sound_speed_factor);
  EXPECT_EQ(a.gamma, b.gamma);
  EXPECT_EQ(a.clamp_negative_pressure, b.clamp_negative_pressure);
  EXPECT_EQ(a.end_time, b.end_time);
  EXPECT_EQ(a.cfl, b.cfl);
  EXPECT_EQ(a.dt_max, b.dt_max);
  EXPECT_EQ(a.max_steps, b.max_steps);
  EXPECT_EQ(a.output_interval, b.output_interval);
  EXPECT_EQ(a.fields, b.fields);
  EXPECT_EQ(a.surface_com_threshold, b.surface_com_threshold);
  EXPECT_EQ(a.surface_min_neighbours, b.surface_min_neighbours);
  EXPECT_EQ(a.density_max_ratio, b.density_max_ratio);
  EXPECT_EQ(a.density_min_ratio, b.density_min_ratio);
  EXPECT_EQ(a.rebalance_threshold, b.rebalance_threshold);
  EXPECT_EQ(a.checkpoint_interval_steps, b.checkpoint_interval_steps);
  EXPECT_EQ(a.checkpoint_keep, b.checkpoint_keep);
  EXPECT_EQ(a.checkpoint_wall_limit, b.checkpoint_wall_limit);
  EXPECT_EQ(a.has_catalyst, b.has_catalyst);
  EXPECT_EQ(a.catalyst_scripts, b.catalyst_scripts);
  EXPECT_EQ(a.catalyst_interval, b.catalyst_interval);
}

TEST(Config, MinimalSceneHasDocumentedDefaults) {
  const SceneConfig c = parseScene(kMinimal, "x/y/dam.toml");
  EXPECT_EQ(c.name, "dam");
  EXPECT_EQ(c.description, "");
  EXPECT_EQ(c.domain.min, (sph::Vec3d{0, 0, 0}));
  EXPECT_EQ(c.domain.max, (sph::Vec3d{1, 1, 1}));
  EXPECT_EQ(c.spacing, 0.05);
  ASSERT_EQ(c.fluids.size(), 1u);
  EXPECT_EQ(c.fluids[0].box.max, (sph::Vec3d{0.5, 0.5, 0.5}));
  EXPECT_EQ(c.fluids[0].velocity, (sph::Vec3d{0, 0, 0}));
  EXPECT_FALSE(c.has_container);
  EXPECT_TRUE(c.container_open_top);
  EXPECT_EQ(c.container_layers, 0);
  EXPECT_TRUE(c.obstacles.empty());
  EXPECT_EQ(c.gravity, (sph::Vec3d{0, 0, -9.81}));
  EXPECT_EQ(c.rest_density, 1000.0);
  EXPECT_EQ(c.viscosity_alpha, 0.02);
  EXPECT_EQ(c.kernel, "cubic_spline");
  EXPECT_EQ(c.h_factor, 1.2);
  EXPECT_EQ(c.max_block_particles, 16);
  EXPECT_EQ(c.solver, "wcsph");
  EXPECT_EQ(c.density_error, 0.01);
  EXPECT_EQ(c.max_iterations, 50);
  EXPECT_EQ(c.min_iterations, 3);
  EXPECT_EQ(c.max_speed, 0.0);
  EXPECT_EQ(c.sound_speed_factor, 10.0);
  EXPECT_EQ(c.gamma, 7);
  EXPECT_TRUE(c.clamp_negative_pressure);
  EXPECT_EQ(c.end_time, 1.0);
  EXPECT_EQ(c.cfl, 0.4);
  EXPECT_EQ(c.dt_max, 1e-3);
  EXPECT_EQ(c.max_steps, 0);
  EXPECT_EQ(c.output_interval, 0.02);
  EXPECT_EQ(c.fields,
            (std::vector<std::string>{"position", "velocity", "density", "pressure", "id"}));
  EXPECT_EQ(c.surface_com_threshold, 0.25);
  EXPECT_EQ(c.surface_min_neighbours, 20);
  EXPECT_EQ(c.density_max_ratio, 1.5);
  EXPECT_EQ(c.density_min_ratio, 0.0);
  EXPECT_EQ(c.rebalance_threshold, 0.1);
  EXPECT_EQ(c.checkpoint_interval_steps, 0);
  EXPECT_EQ(c.checkpoint_keep, 3);
  EXPECT_EQ(c.checkpoint_wall_limit, 0.0);
  EXPECT_EQ(parseScene(kMinimal, "").name, "scene");
}

TEST(Config, ValuesAreStored) {
  const SceneConfig c = parseScene(kMinimal + R"(
[scene]
name = "tank"
[time]
end = 2
max_steps = 100
[output]
fields = ["density"]
[[obstacle]]
min = [0.6, 0.6, 0]
max = [0.7, 0.7, 0.2]
)",
                                   "a.toml");
  EXPECT_EQ(c.name, "tank");
  EXPECT_EQ(c.end_time, 2.0);
  EXPECT_EQ(c.max_steps, 100);
  EXPECT_EQ(c.fields, (std::vector<std::string>{"position", "density"}));
  ASSERT_EQ(c.obstacles.size(), 1u);
  EXPECT_EQ(c.obstacles[0].box.max, (sph::Vec3d{0.7, 0.7, 0.2}));
}

TEST(Config, PcisphKeys) {
  const SceneConfig c = parseScene(kMinimal, "x.toml",
                                   {"solver.method=\"pcisph\"", "solver.density_error=0.001",
                                    "solver.max_iterations=20", "solver.min_iterations=2"});
  EXPECT_EQ(c.solver, "pcisph");
  EXPECT_EQ(c.density_error, 0.001);
  EXPECT_EQ(c.max_iterations, 20);
  EXPECT_EQ(c.min_iterations, 2);
  EXPECT_CONTAINS(errorOf(kMinimal, {"solver.method=\"sph\""}), "wcsph, pcisph");
  EXPECT_CONTAINS(errorOf(kMinimal, {"solver.density_error=0"}), "solver.density_error");
  const std::string e = errorOf(kMinimal, {"solver.min_iterations=8", "solver.max_iterations=4"});
  EXPECT_CONTAINS(e, "solver.min_iterations = 8 exceeds solver.max_iterations = 4");
}

TEST(Config, UnknownKeySuggestsNearest) {
  const std::string m = errorOf(kMinimal + "[time]\nned = 2\n");
  EXPECT_CONTAINS(m, "configs/x.toml");
  EXPECT_CONTAINS(m, "time.ned");
  EXPECT_CONTAINS(m, "did you mean 'time.end'");
}

TEST(Config, UnknownKeyFarFromAnyListsValidKeys) {
  const std::string m = errorOf(kMinimal + "[time]\nqqqqqqqq = 2\n");
  EXPECT_CONTAINS(m, "time.qqqqqqqq");
  EXPECT_EQ(m.find("did you mean"), std::string::npos) << m;
  EXPECT_CONTAINS(m, "end, cfl, dt_max, max_steps");
}

TEST(Config, UnknownSection) {
  const std::string m = errorOf(kMinimal + "[tiem]\nend = 2\n");
  EXPECT_CONTAINS(m, "configs/x.toml");
  EXPECT_CONTAINS(m, "unknown section 'tiem'");
  EXPECT_CONTAINS(m, "did you mean 'time'");
}

TEST(Config, UnknownKeyInsideFluid) {
  const std::string m = errorOf(kMinimal + "velocty = [1, 0, 0]\n");
  EXPECT_CONTAINS(m, "fluid[0].velocty");
  EXPECT_CONTAINS(m, "did you mean 'fluid[0].velocity'");
}

TEST(Config, WrongTypeString) {
  const std::string m = errorOf(kMinimal + "[time]\nend = \"soon\"\n");
  EXPECT_CONTAINS(m, "configs/x.toml: time.end:");
  EXPECT_CONTAINS(m, "expected number (s)");
  EXPECT_CONTAINS(m, "\"soon\"");
}

TEST(Config, IntegerKeyRejectsFloatNumberKeyAcceptsInteger) {
  const std::string m = errorOf(kMinimal + "[sph]\nmax_block_particles = 32.5\n");
  EXPECT_CONTAINS(m, "sph.max_block_particles");
  EXPECT_CONTAINS(m, "expected integer");
  EXPECT_CONTAINS(m, "32.5");
  EXPECT_CONTAINS(errorOf(kMinimal + "[eos]\ngamma = 7.0\n"), "expected integer");
  EXPECT_EQ(parseScene(kMinimal + "[time]\nend = 3\n", "a.toml").end_time, 3.0);
}

TEST(Config, Vec3WithTwoEntriesOrNonNumbers) {
  std::string m = errorOf(kMinimal + "[physics]\ngravity = [0, -9.81]\n");
  EXPECT_CONTAINS(m, "physics.gravity");
  EXPECT_CONTAINS(m, "expected vec3");
  EXPECT_CONTAINS(m, "(m/s^2)");
  m = errorOf(kMinimal + "[physics]\ngravity = [0, \"a\", 1]\n");
  EXPECT_CONTAINS(m, "physics.gravity: expected vec3");
}

TEST(Config, OutOfRange) {
  const std::string m = errorOf(kMinimal + "[time]\ncfl = 5\n");
  EXPECT_CONTAINS(m, "time.cfl");
  EXPECT_CONTAINS(m, "5");
  EXPECT_CONTAINS(m, "(0, 2]");
  const std::string s = errorOf(kMinimal + "[time]\ndt_max = 0\n");
  EXPECT_CONTAINS(s, "(0, 1] s");
  EXPECT_CONTAINS(errorOf(kMinimal + "[guards]\ndensity_min_ratio = 1\n"), "[0, 1)");
}

TEST(Config, BadEnumListsAllowedValues) {
  const std::string m = errorOf(kMinimal + "[sph]\nkernel = \"quintic\"\n");
  EXPECT_CONTAINS(m, "sph.kernel");
  EXPECT_CONTAINS(m, "quintic");
  EXPECT_CONTAINS(m, "cubic_spline, wendland_c2");
  EXPECT_CONTAINS(errorOf(kMinimal + "[output]\nfields = [\"position\", \"temp\"]\n"),
                  "position, velocity, density, pressure, id");
}

// sph.wall_density (kernels/pair_terms.cuh): "rest" by default; a bad value or a solver it does not
// serve is an error naming the key.
TEST(Config, WallDensity) {
  EXPECT_EQ(parseScene(kMinimal, "x.toml", {}).wall_density, "rest");
  EXPECT_EQ(parseScene(kMinimal, "x.toml", {"sph.wall_density=extrapolated"}).wall_density,
            "extrapolated");
  std::string m = errorOf(kMinimal + "[sph]\nwall_density = \"shepherd\"\n");
  EXPECT_CONTAINS(m, "sph.wall_density");
  EXPECT_CONTAINS(m, "shepherd");
  EXPECT_CONTAINS(m, "rest, extrapolated");
  m = errorOf(kMinimal, {"sph.wall_density=extrapolated", "solver.method=pcisph"});
  EXPECT_CONTAINS(m, "sph.wall_density");
  EXPECT_CONTAINS(m, "WCSPH option");
  m = errorOf(kMinimal, {"sph.wall_density=extrapolated", "sph.density=continuity"});
  EXPECT_CONTAINS(m, "sph.wall_density");
  EXPECT_CONTAINS(m, "needs sph.density = \"summation\"");
}

// sph.shifting (kernels/shifting.cuh): "none" by default, and nothing of it reaches the physics
// then; bad values, ranges and the solvers it does not serve are errors naming the key.
TEST(Config, Shifting) {
  const SceneConfig d = parseScene(kMinimal, "x.toml", {});
  EXPECT_EQ(d.shifting, "none");
  EXPECT_EQ(sph::buildScene(d).phys.shifting, sph::Shifting::kNone);
  const SceneConfig c = parseScene(kMinimal, "x.toml",
                                   {"sph.shifting=fickian", "sph.shifting_coefficient=2",
                                    "sph.shifting_surface_divergence=2.7"});
  EXPECT_EQ(c.shifting, "fickian");
  const sph::Scene sc = sph::buildScene(c);
  EXPECT_EQ(sc.phys.shifting, sph::Shifting::kFickian);
  EXPECT_FLOAT_EQ(sc.phys.shift_coefficient, float(2.0 * c.h_factor * c.spacing));
  EXPECT_FLOAT_EQ(sc.phys.shift_divergence, 2.7f);
  std::string m = errorOf(kMinimal + "[sph]\nshifting = \"lind\"\n");
  EXPECT_CONTAINS(m, "sph.shifting");
  EXPECT_CONTAINS(m, "none, fickian");
  m = errorOf(kMinimal, {"sph.shifting=fickian", "sph.shifting_coefficient=0"});
  EXPECT_CONTAINS(m, "sph.shifting_coefficient");
  m = errorOf(kMinimal, {"sph.shifting=fickian", "sph.shifting_surface_divergence=3.5"});
  EXPECT_CONTAINS(m, "sph.shifting_surface_divergence");
  m = errorOf(kMinimal, {"sph.shifting=fickian", "solver.method=pcisph"});
  EXPECT_CONTAINS(m, "sph.shifting");
  EXPECT_CONTAINS(m, "WCSPH option");
  m = errorOf(kMinimal, {"sph.shifting=fickian", "sph.density=continuity"});
  EXPECT_CONTAINS(m, "sph.shifting");
  EXPECT_CONTAINS(m, "needs sph.density = \"summation\"");
}

TEST(Config, RenderCompositing) {
  EXPECT_EQ(parseScene(kMinimal, "x.toml", {}).render_compositing, "exact");
  EXPECT_EQ(parseScene(kMinimal + "[render]\ncompositing = \"exact\"\n", "x.toml", {})
                .render_compositing,
            "exact");
  const SceneConfig sc = parseScene(kMinimal + "[render]\ncompositing = \"scalable\"\n", "x.toml", {});
  EXPECT_EQ(sc.render_compositing, "scalable");
  EXPECT_EQ(sc.render_depth_compositing, "auto");
  EXPECT_EQ(parseScene(kMinimal + "[render]\ncompositing = \"scalable\"\n"
                       "depth_compositing = \"direct_send\"\n", "x.toml", {})
                .render_depth_compositing,
            "direct_send");
  EXPECT_CONTAINS(errorOf(kMinimal + "[render]\ncompositing = \"fast\"\n"), "exact, scalable");
  // The image algorithm belongs to the scalable mode; unknown algorithms name the choices.
  const std::string m = errorOf(kMinimal + "[render]\ndepth_compositing = \"binary_swap\"\n");
  EXPECT_CONTAINS(m, "render.depth_compositing");
  EXPECT_CONTAINS(m, "applies only to render.compositing = \"scalable\"");
  EXPECT_CONTAINS(errorOf(kMinimal + "[render]\ncompositing = \"scalable\"\n"
                                     "depth_compositing = \"tree\"\n"),
                  "auto, binary_swap, direct_send");
}

// [catalyst] (issue 14): scripts that exist, an interval >= 1; absent means no Catalyst, and
// the resolved scene then has no [catalyst] table.
TEST(Config, CatalystKeys) {
  const std::string script = std::string(SPH_SOURCE_DIR) + "/configs/catalyst/pressure_png.py";
  const SceneConfig none = parseScene(kMinimal, "x.toml");
  EXPECT_FALSE(none.has_catalyst);
  EXPECT_EQ(sph::resolvedSceneToml(none).find("[catalyst]"), std::string::npos);
  const std::string with = kMinimal + "[catalyst]\nscripts = [\"" + script + "\"]\ninterval = 5\n";
  const SceneConfig c = parseScene(with, "x.toml");
  EXPECT_TRUE(c.has_catalyst);
  EXPECT_EQ(c.catalyst_scripts, std::vector<std::string>{script});
  EXPECT_EQ(c.catalyst_interval, 5);
  EXPECT_EQ(parseScene(kMinimal + "[catalyst]\nscripts = [\"" + script + "\"]\n", "x.toml")
                .catalyst_interval,
            1);
  expectSameConfig(c, parseScene(sph::resolvedSceneToml(c), "x.toml"));
  // Through --set, the way the tests pass it.
  const SceneConfig o = parseScene(kMinimal, "x.toml", {"catalyst.scripts=[\"" + script + "\"]"});
  EXPECT_TRUE(o.has_catalyst);
  EXPECT_EQ(o.catalyst_scripts, std::vector<std::string>{script});
}

TEST(Config, CatalystErrorsNameTheKeyAndValue) {
  const std::string script = std::string(SPH_SOURCE_DIR) + "/configs/catalyst/pressure_png.py";
  std::string m = errorOf(kMinimal + "[catalyst]\nscripts = [\"" + script +
                          "\", \"no/such_pipeline.py\"]\n");
  EXPECT_CONTAINS(m, "configs/x.toml: catalyst.scripts[1]");
  EXPECT_CONTAINS(m, "cannot open Catalyst script 'no/such_pipeline.py'");
  EXPECT_CONTAINS(m, "No such file");
  m = errorOf(kMinimal + "[catalyst]\nscripts = [\"" + script + "\"]\ninterval = 0\n");
  EXPECT_CONTAINS(m, "catalyst.interval");
  EXPECT_CONTAINS(m, "value 0 is out of range [1, 1000000000]");
  m = errorOf(kMinimal, {"catalyst.scripts=[\"" + script + "\"]", "catalyst.interval=-3"});
  EXPECT_CONTAINS(m, "catalyst.interval");
  EXPECT_CONTAINS(m, "--set catalyst.interval=-3");
  EXPECT_CONTAINS(errorOf(kMinimal + "[catalyst]\ninterval = 2\n"),
                  "catalyst.scripts: missing required key");
  EXPECT_CONTAINS(errorOf(kMinimal + "[catalyst]\nscripts = []\n"),
                  "catalyst.scripts: the list is empty");
  EXPECT_CONTAINS(errorOf(kMinimal + "[catalyst]\nscripts = \"" + script + "\"\n"),
                  "expected list of strings");
  m = errorOf(kMinimal + "[catalyst]\nscripts = [\"" + std::string(SPH_SOURCE_DIR) + "\"]\n");
  EXPECT_CONTAINS(m, "catalyst.scripts[0]");
  EXPECT_CONTAINS(m, "is a folder");
  EXPECT_CONTAINS(errorOf(kMinimal + "[catalyst]\nscript = []\n"), "did you mean 'catalyst.scripts'");
}

TEST(Config, MissingRequiredKey) {
  const std::string text = R"(
[domain]
min = [0, 0, 0]
max = [1, 1, 1]
[[fluid]]
min = [0, 0, 0]
max = [0.5, 0.5, 0.5]
)";
  const std::string m = errorOf(text);
  EXPECT_CONTAINS(m, "configs/x.toml: particles.spacing: missing required key");
  EXPECT_CONTAINS(errorOf(kMinimal + "[container]\nmin = [0, 0, 0]\n"),
                  "container.max: missing required key");
}

TEST(Config, MissingFluid) {
  const std::string text =
      "[domain]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n"
      "[particles]\nspacing = 0.1\n";
  const std::string m = errorOf(text);
  EXPECT_CONTAINS(m, "configs/x.toml: fluid:");
  EXPECT_CONTAINS(m, "[[fluid]]");
}

TEST(Config, FluidOutsideDomain) {
  const std::string m = errorOf(kMinimal + "[[fluid]]\nmin = [0.5, 0.5, 0.5]\nmax = [1, 1, 1.5]\n");
  EXPECT_CONTAINS(m, "configs/x.toml: fluid[1].max:");
  EXPECT_CONTAINS(m, "outside the domain");
}

TEST(Config, DomainMinNotBelowMax) {
  const std::string text = R"(
[domain]
min = [0, 1, 0]
max = [1, 1, 1]
[particles]
spacing = 0.05
[[fluid]]
min = [0, 0, 0]
max = [0.5, 0.5, 0.5]
)";
  const std::string m = errorOf(text);
  EXPECT_CONTAINS(m, "domain.max");
  EXPECT_CONTAINS(m, "axis y");
}

TEST(Config, SpacingMustBeSmallerThanFluidBox) {
  const std::string m =
      errorOf(kMinimal + "[[fluid]]\nmin = [0.6, 0.6, 0.6]\nmax = [0.9, 0.9, 0.64]\n");
  EXPECT_CONTAINS(m, "particles.spacing");
  EXPECT_CONTAINS(m, "fluid[1]");
}

TEST(Config, MalformedTomlReportsLine) {
  const std::string m = errorOf("[domain]\nmin = [0, 0, 0]\nmax = [1, 1\n");
  EXPECT_CONTAINS(m, "configs/x.toml");
  EXPECT_CONTAINS(m, "line 3");
}

TEST(Config, MissingFileNamesPath) {
  const std::string path = "/nonexistent/dir/scene.toml";
  try {
    sph::loadScene(path);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_CONTAINS(e.what(), "cannot open scene file '" + path + "'");
    EXPECT_CONTAINS(e.what(), "No such file");
  }
}

TEST(Config, LoadSceneReadsFile) {
  const std::string path = ::testing::TempDir() + "sph_test_config_tank.toml";
  {
    std::ofstream f(path);
    f << kMinimal;
  }
  const SceneConfig c = sph::loadScene(path, {"time.end=4"});
  EXPECT_EQ(c.name, "sph_test_config_tank");
  EXPECT_EQ(c.end_time, 4.0);
  std::remove(path.c_str());
}

TEST(Config, OverrideNumberVecAndBareString) {
  const SceneConfig c =
      parseScene(kMinimal, "a.toml",
                 {"time.end=2", "physics.gravity=[0,0,-1]", "sph.kernel=wendland_c2",
                  "scene.description=\"quoted text\"", "eos.clamp_negative=false"});
  EXPECT_EQ(c.end_time, 2.0);
  EXPECT_EQ(c.gravity, (sph::Vec3d{0, 0, -1}));
  EXPECT_EQ(c.kernel, "wendland_c2");
  EXPECT_EQ(c.description, "quoted text");
  EXPECT_FALSE(c.clamp_negative_pressure);
  EXPECT_EQ(parseScene(kMinimal, "a.toml", {"sph.kernel=\"wendland_c2\""}).kernel, "wendland_c2");
}

TEST(Config, OverrideArrayElement) {
  const SceneConfig c = parseScene(kMinimal, "a.toml", {"fluid[0].velocity=[1,0,0]"});
  ASSERT_EQ(c.fluids.size(), 1u);
  EXPECT_EQ(c.fluids[0].velocity, (sph::Vec3d{1, 0, 0}));
  EXPECT_EQ(c.fluids[0].box.max, (sph::Vec3d{0.5, 0.5, 0.5}));
  EXPECT_CONTAINS(errorOf(kMinimal, {"fluid.velocity=[1,0,0]"}), "fluid[0].velocity");
  EXPECT_CONTAINS(errorOf(kMinimal, {"fluid[5].velocity=[1,0,0]"}), "out of range");
}

TEST(Config, OverrideValueIsValidated) {
  const std::string m = errorOf(kMinimal, {"time.cfl=5"});
  EXPECT_CONTAINS(m, "time.cfl");
  EXPECT_CONTAINS(m, "(0, 2]");
  EXPECT_CONTAINS(m, "--set time.cfl=5");
  EXPECT_CONTAINS(errorOf(kMinimal, {"sph.kernel=quintic"}), "cubic_spline, wendland_c2");
}

TEST(Config, OverrideUnknownKey) {
  const std::string m = errorOf(kMinimal, {"time.ned=2"});
  EXPECT_CONTAINS(m, "--set time.ned=2");
  EXPECT_CONTAINS(m, "did you mean 'time.end'");
  EXPECT_CONTAINS(errorOf(kMinimal, {"tmie.end=2"}), "did you mean 'time'");
}

TEST(Config, OverrideWithoutEquals) {
  const std::string m = errorOf(kMinimal, {"time.end"});
  EXPECT_CONTAINS(m, "--set time.end");
  EXPECT_CONTAINS(m, "section.key=value");
}

TEST(Config, ResolvedTomlRoundTripMinimal) {
  const SceneConfig a = parseScene(kMinimal, "dam.toml");
  const std::string text = sph::resolvedSceneToml(a);
  EXPECT_CONTAINS(text, "[time]");
  EXPECT_CONTAINS(text, "# end: number (s)");
  EXPECT_CONTAINS(text, "# gravity: vec3 [x, y, z] of numbers (m/s^2)");
  const SceneConfig b = parseScene(text, "other.toml");
  expectSameConfig(a, b);
}

TEST(Config, ResolvedTomlRoundTripFullScene) {
  const std::string text = R"(
[scene]
name = "box_scene-2.v1"
description = "two fluids, a container and an obstacle: \"quoted\" \\ escapes"
[domain]
min = [-1.5, -0.25, 0]
max = [3, 2, 2.5]
[particles]
spacing = 0.01
[container]
min = [-1, 0, 0]
max = [2.5, 1.5, 2]
open_top = false
layers = 3
[physics]
gravity = [0.1, -0.2, -9.80665]
rest_density = 998.2
viscosity_alpha = 0.05
[sph]
kernel = "wendland_c2"
h_factor = 1.3
max_block_particles = 128
[eos]
max_speed = 4.5
sound_speed_factor = 12.5
gamma = 3
clamp_negative = false
[time]
end = 0.30000000000000004
cfl = 0.25
dt_max = 0.0005
max_steps = 123456789012
[output]
interval = 0.1
fields = ["pressure", "position", "id"]
[surface]
com_threshold = 0.33
min_neighbours = 15
[guards]
density_max_ratio = 2.5
density_min_ratio = 0.5
[[fluid]]
min = [-1, 0, 0]
max = [0, 1, 1]
velocity = [0.5, 0, -0.125]
[[fluid]]
min = [1, 0.5, 0.5]
max = [2, 1.5, 1.7]
[[obstacle]]
min = [0.2, 0.2, 0]
max = [0.4, 0.4, 0.6]
)";
  SceneConfig a = parseScene(text, "full.toml");
  EXPECT_TRUE(a.has_container);
  EXPECT_EQ(a.fluids.size(), 2u);
  EXPECT_EQ(a.obstacles.size(), 1u);
  EXPECT_EQ(a.end_time, 0.1 + 0.2);
  EXPECT_EQ(a.fields, (std::vector<std::string>{"pressure", "position", "id"}));
  // Values that need all 17 digits.
  a.spacing = 1.0 / 300.0;
  a.fluids[1].velocity = {1.0 / 3.0, -2.0 / 7.0, 1e-300};
  a.gravity = {0, 0, -9.81 * (1.0 + 1e-15)};
  a.domain.max[0] = 1e6 / 3.0;
  const SceneConfig b = parseScene(sph::resolvedSceneToml(a), "full.toml");
  expectSameConfig(a, b);
}

TEST(Config, HashTextFnv1a64) {
  EXPECT_EQ(sph::hashText(""), "cbf29ce484222325");
  EXPECT_EQ(sph::hashText("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(sph::hashText("foobar"), "85944171f73967e8");
}

TEST(Config, SchemaHelpListsEveryKey) {
  const std::string help = sph::schemaHelp();
  for (const auto& k : sph::schema::keys()) {
    EXPECT_CONTAINS(help, std::string(".") + k.name);
    EXPECT_CONTAINS(help, k.description);
  }
  EXPECT_CONTAINS(help, "time.end");
  EXPECT_CONTAINS(help, "fluid[i].min");
  EXPECT_CONTAINS(help, "required");
  EXPECT_CONTAINS(help, "(0, 1000000]");
}

}  // namespace
