// Probes (solver/probes.h): point interpolation, gauges, surge front, density statistics, order
// independence, and the scene keys' checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "core/config.h"
#include "core/scene.h"
#include "solver/probes.h"

using namespace sph;

namespace {

// A 0.1 m cube of water at dx = 0.01 (1,000 particles, no walls) with the given probe lines.
const char* kBase = R"(
[domain]
min = [-0.5, -0.5, -0.5]
max = [0.5, 0.5, 0.5]
[particles]
spacing = 0.01
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
)";

Scene sceneWith(const std::string& probes) {
  return buildScene(parseScene(std::string(kBase) + probes, "probe_test.toml"));
}

void setRest(Scene& sc) {
  auto& s = sc.particles;
  for (std::size_t i = 0; i < s.size(); ++i) s.rho[i] = float(sc.cfg.rest_density);
}

}  // namespace

TEST(Probes, ShepardInterpolationReproducesConstantAndLinearFields) {
  Scene sc = sceneWith(R"(
[[probe]]
name = "c"
position = [0.05, 0.05, 0.05]
quantity = "pressure"
[[probe]]
name = "edge"
position = [0.1, 0.05, 0.05]
quantity = "pressure"
[[probe]]
name = "v"
position = [0.05, 0.05, 0.05]
quantity = "velocity"
)");
  setRest(sc);
  auto& s = sc.particles;
  // p linear in z, v constant: the centre sits symmetrically in the lattice, so the Shepard
  // average of a linear field is its value there; the edge probe (half the support is empty)
  // still reads a constant field exactly.
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.p[i] = 1000.0f + 5000.0f * s.z[i];
    s.vx[i] = 0.5f, s.vy[i] = -0.25f, s.vz[i] = 2.0f;
  }
  ProbeSet set(sc.cfg, sc.phys);
  ASSERT_EQ(set.columns().size(), 5u);
  EXPECT_EQ(set.columns()[0], "c_p [Pa]");
  EXPECT_EQ(set.columns()[2], "v_vx [m/s]");
  auto v = set.evaluate(s);
  EXPECT_NEAR(v[0], 1000.0 + 5000.0 * 0.05, 1e-3);
  EXPECT_NEAR(v[1], 1000.0 + 5000.0 * 0.05, 1e-3);  // symmetric in z too
  EXPECT_NEAR(v[2], 0.5, 1e-6);
  EXPECT_NEAR(v[3], -0.25, 1e-6);
  EXPECT_NEAR(v[4], 2.0, 1e-6);
  for (std::size_t i = 0; i < s.size(); ++i) s.p[i] = 777.0f;
  v = set.evaluate(s);
  EXPECT_NEAR(v[1], 777.0, 1e-3);
}

TEST(Probes, BoundaryParticlesNeverContributeAndEmptyProbesReadAir) {
  Scene sc = sceneWith(R"(
[[probe]]
name = "wall"
position = [0.1, 0.05, 0.05]
[[probe]]
name = "air"
position = [0.3, 0.3, 0.3]
quantity = "pressure"
[[probe]]
name = "airv"
position = [0.3, 0.3, 0.3]
quantity = "velocity"
[[probe]]
name = "airrho"
position = [0.3, 0.3, 0.3]
quantity = "density"
)");
  setRest(sc);
  auto& s = sc.particles;
  for (std::size_t i = 0; i < s.size(); ++i) s.p[i] = 100.0f;
  ProbeSet set(sc.cfg, sc.phys);
  const auto before = set.evaluate(s);
  // A wall particle right at the probe with a huge pressure changes nothing.
  s.push(0.1f, 0.05f, 0.05f, 0, 0, 0, 1.0f, kBoundary);
  s.rho.back() = 1000.0f;
  s.p.back() = 1e9f;
  const auto after = set.evaluate(s);
  EXPECT_EQ(before[0], after[0]);
  EXPECT_NEAR(after[0], 100.0, 1e-3);
  EXPECT_EQ(after[1], 0.0);  // pressure of air
  EXPECT_TRUE(std::isnan(after[2]) && std::isnan(after[3]) && std::isnan(after[4]));
  EXPECT_TRUE(std::isnan(after[5]));
}

TEST(Probes, GaugesFrontAndDensityStatistics) {
  Scene sc = sceneWith(R"(
[probes]
surge_front = true
front_origin = [0.0, 0.0, 0.0]
density = true
[[gauge]]
name = "wet"
x = 0.05
y = 0.05
[[gauge]]
name = "raised"
x = 0.05
y = 0.05
z0 = 0.04
[[gauge]]
name = "dry"
x = 0.3
y = 0.05
)");
  setRest(sc);
  auto& s = sc.particles;
  const std::size_t n = s.size();
  s.rho[7] = 1.02f * 1000.0f;  // one compressed particle
  s.rho[8] = 0.99f * 1000.0f;  // one stretched particle
  ProbeSet set(sc.cfg, sc.phys);
  ASSERT_EQ(set.columns().size(), 6u);
  EXPECT_EQ(set.columns()[3], "front [m]");
  const auto v = set.evaluate(s);
  EXPECT_NEAR(v[0], 0.1, 1e-6);   // top particle centre 0.095 + dx/2
  EXPECT_NEAR(v[1], 0.06, 1e-6);  // above z0 = 0.04
  EXPECT_EQ(v[2], 0.0);           // dry
  EXPECT_NEAR(v[3], 0.1, 1e-6);   // front = block face
  EXPECT_NEAR(v[4], 0.02, 1e-6);
  EXPECT_NEAR(v[5], (0.02 + 0.01) / double(n), 1e-8);
}

TEST(Probes, FrontIgnoresAirborneFluidWithMaxHeight) {
  const std::string front = R"(
[probes]
surge_front = true
front_direction = [2.0, 0.0, 0.0]
)";
  Scene all = sceneWith(front);
  Scene low = sceneWith(front + "front_max_height = 0.05\n");
  for (Scene* sc : {&all, &low}) {
    setRest(*sc);
    sc->particles.push(0.4f, 0.05f, 0.3f, 0, 0, 0, 1.0f, kFluid);  // a splash ahead, in the air
    sc->particles.rho.back() = 1000.0f;
  }
  EXPECT_NEAR(ProbeSet(all.cfg, all.phys).evaluate(all.particles)[0], 0.405, 1e-6);
  EXPECT_NEAR(ProbeSet(low.cfg, low.phys).evaluate(low.particles)[0], 0.1, 1e-6);
}

TEST(Probes, ResultsDoNotDependOnParticleOrder) {
  Scene sc = sceneWith(R"(
[probes]
surge_front = true
density = true
[[probe]]
name = "p"
position = [0.031, 0.047, 0.052]
[[probe]]
name = "u"
position = [0.071, 0.022, 0.013]
quantity = "velocity"
)");
  auto& s = sc.particles;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1, 1);
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.rho[i] = 1000.0f * (1 + 0.01f * u(rng));
    s.p[i] = 1e4f * (1 + u(rng));
    s.vx[i] = u(rng), s.vy[i] = u(rng), s.vz[i] = u(rng);
    s.x[i] += 1e-3f * u(rng);
  }
  ProbeSet set(sc.cfg, sc.phys);
  const auto ref = set.evaluate(s);
  std::vector<uint32_t> perm(s.size());
  std::iota(perm.begin(), perm.end(), 0u);
  std::shuffle(perm.begin(), perm.end(), rng);
  ParticleStore shuffled = s;
  shuffled.permute(perm);
  const auto got = set.evaluate(shuffled);
  ASSERT_EQ(ref.size(), got.size());
  for (std::size_t k = 0; k < ref.size(); ++k) EXPECT_EQ(ref[k], got[k]) << set.columns()[k];
}

TEST(Probes, SceneKeysAreChecked) {
  auto message = [](const std::string& extra) {
    try {
      parseScene(std::string(kBase) + extra, "probe_test.toml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("[[probe]]\nname = \"a b\"\nposition = [0, 0, 0]\n").find("probe[0].name"),
            std::string::npos);
  EXPECT_NE(message("[[probe]]\nname = \"a\"\nposition = [0, 0, 0]\n[[gauge]]\nname = \"a\"\nx = "
                    "0\ny = 0\n")
                .find("gauge[0].name: name \"a\" is already used by probe[0].name"),
            std::string::npos);
  EXPECT_NE(message("[[probe]]\nname = \"a\"\nposition = [0, 0, 0]\nquantity = \"presure\"\n")
                .find("did you mean 'pressure'"),
            std::string::npos);
  EXPECT_NE(message("[[probe]]\nname = \"a\"\n").find("probe[0].position: missing required key"),
            std::string::npos);
  EXPECT_NE(message("[probes]\nsurge_front = true\nfront_direction = [0, 0, 0]\n")
                .find("probes.front_direction"),
            std::string::npos);
  EXPECT_NE(message("[probes]\ninterval_steps = 0\n").find("probes.interval_steps"),
            std::string::npos);
  // The resolved scene round-trips the probe sections.
  const SceneConfig c = parseScene(std::string(kBase) +
                                       "[probes]\nsurge_front = true\n[[probe]]\nname = \"a\"\n"
                                       "position = [0.1, 0.2, 0.3]\nquantity = \"density\"\n"
                                       "[[gauge]]\nname = \"g\"\nx = 1\ny = 2\nz0 = 0.5\n",
                                   "probe_test.toml");
  const SceneConfig back = parseScene(resolvedSceneToml(c), "resolved.toml");
  ASSERT_EQ(back.probes.size(), 1u);
  ASSERT_EQ(back.gauges.size(), 1u);
  EXPECT_EQ(back.probes[0].quantity, "density");
  EXPECT_EQ(back.probes[0].position[2], 0.3);
  EXPECT_EQ(back.gauges[0].z0, 0.5);
  EXPECT_TRUE(back.surge_front);
}
