// Probes (solver/probes.h): point interpolation, gauges, surge front, density statistics, order
// independence, the scene keys' checks, and the host side of the backend path (ProbeRows: rows
// in any order give the reference terms, the device's ordered maxima, the CPU backend in place).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>

#include "core/config.h"
#include "core/scene.h"
#include "core/wall_sensor.h"
#include "solver/probes.h"
#include "solver/solver.h"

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
method = "highest"
[[gauge]]
name = "raised"
x = 0.05
y = 0.05
z0 = 0.04
method = "highest"
[[gauge]]
name = "dry"
x = 0.3
y = 0.05
method = "highest"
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

TEST(Probes, FractionGaugeIgnoresADropletThatTheHighestParticleReads) {
  // The 0.1 m cube of water (dx = 0.01) under the gauges' line; method = "fraction" (the
  // default) finds the level where the fluid fraction falls below 1/2, "highest" the top
  // particle plus dx/2.
  Scene sc = sceneWith(R"(
[[gauge]]
name = "wave"
x = 0.05
y = 0.05
[[gauge]]
name = "raised"
x = 0.05
y = 0.05
z0 = 0.04
[[gauge]]
name = "top"
x = 0.05
y = 0.05
method = "highest"
[[gauge]]
name = "dry"
x = 0.3
y = 0.05
)");
  setRest(sc);
  ASSERT_EQ(sc.cfg.gauges[0].method, "fraction");
  const double dx = sc.cfg.spacing;
  const auto before = ProbeSet(sc.cfg, sc.phys).evaluate(sc.particles);
  EXPECT_NEAR(before[0], 0.1, 0.25 * dx);  // the column's top face, within a quarter spacing
  EXPECT_NEAR(before[1], before[0] - 0.04, 1e-9);
  EXPECT_NEAR(before[2], 0.1, 1e-6);
  EXPECT_EQ(before[3], 0.0);
  // A droplet of two particles 0.1 m above the water, on the gauges' line.
  for (float dy : {-0.005f, 0.005f}) {
    sc.particles.push(0.05f, 0.05f + dy, 0.2f, 0, 0, -1.0f, sc.particles.mass[0], kFluid);
    sc.particles.rho.back() = 1000.0f;
  }
  const auto after = ProbeSet(sc.cfg, sc.phys).evaluate(sc.particles);
  EXPECT_EQ(after[0], before[0]) << "the droplet changed the fraction gauge";
  EXPECT_NEAR(after[2], 0.205, 1e-6) << "the highest particle is the droplet's";
  // Lower the water: the fraction gauge follows the column, a quarter spacing at most off.
  Scene half = sceneWith("[[gauge]]\nname = \"w\"\nx = 0.05\ny = 0.05\n");
  setRest(half);
  ParticleStore low;
  for (std::size_t i = 0; i < half.particles.size(); ++i)
    if (half.particles.z[i] < 0.06f) low.pushRecord(half.particles.record(i));
  EXPECT_NEAR(ProbeSet(half.cfg, half.phys).evaluate(low)[0], 0.06, 0.25 * dx);
}

TEST(Probes, WallSensorAveragesTheDiscOnItsWallFace) {
  // Water 0.1 m deep in a tank; a sensor of 2 cm diameter on the x = 0 wall, and point probes
  // at the disc's sample points (13 on a 5 mm grid within a radius of 1 cm).
  const char* tank = R"(
[domain]
min = [-0.2, -0.2, -0.2]
max = [0.4, 0.3, 0.4]
[particles]
spacing = 0.01
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.1, 0.1]
[container]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.1, 0.2]
)";
  auto scene = [&](const std::string& probes) {
    return buildScene(parseScene(std::string(tank) + probes, "sensor_test.toml"));
  };
  const Vec3d centre{0.0, 0.05, 0.03};
  const std::vector<Vec3d> pts = discPoints(centre, 0, 0.02, 0.005);
  ASSERT_EQ(pts.size(), 13u);
  for (const Vec3d& q : pts) EXPECT_EQ(q[0], 0.0) << "the disc lies in the wall's plane";
  std::string points;
  for (std::size_t k = 0; k < pts.size(); ++k)
    points += fmt::format("[[probe]]\nname = \"p{}\"\nposition = [{}, {}, {}]\n", k, pts[k][0],
                          pts[k][1], pts[k][2]);
  Scene sc = scene(
      "[[probe]]\nname = \"disc\"\nposition = [0.0, 0.05, 0.03]\ndiameter = 0.02\n"
      "[[probe]]\nname = \"centre\"\nposition = [0.0, 0.05, 0.03]\n"
      "[[probe]]\nname = \"surface\"\nposition = [0.0, 0.05, 0.1]\ndiameter = 0.06\n" +
      points);
  ASSERT_EQ(wallFaceAxis(sc.cfg, centre, 0.005), 0);
  setRest(sc);
  auto& s = sc.particles;
  for (std::size_t i = 0; i < s.size(); ++i) s.p[i] = float(1e4 * s.z[i] * s.z[i]);  // curved
  ProbeSet set(sc.cfg, sc.phys);
  const auto v = set.evaluate(s);
  double mean = 0;
  for (std::size_t k = 0; k < pts.size(); ++k) mean += v[3 + k];
  mean /= double(pts.size());
  EXPECT_NEAR(v[0], mean, 1e-9 * mean) << "the disc reads the mean of its points";
  EXPECT_GT(std::fabs(v[0] - v[1]), 1e-3 * v[1]) << "and not its centre's value";
  // A disc across the water line: its points with no fluid within 2h are in air and read 0, the
  // others the (Shepard-normalised) constant; the disc reads their mean.
  for (std::size_t i = 0; i < s.size(); ++i) s.p[i] = 100.0f;
  const auto c = set.evaluate(s);
  EXPECT_NEAR(c[0], 100.0, 1e-6);
  const auto surf = discPoints({0.0, 0.05, 0.1}, 0, 0.06, 0.005);
  std::size_t air = 0;
  for (const Vec3d& q : surf) {
    bool wet = false;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double dx = s.x[i] - q[0], dy = s.y[i] - q[1], dz = s.z[i] - q[2];
      wet |= s.kind[i] == kFluid && dx * dx + dy * dy + dz * dz < sc.phys.support2;
    }
    air += !wet;
  }
  EXPECT_GT(air, 0u);
  EXPECT_LT(air, surf.size());
  EXPECT_NEAR(c[2], 100.0 * double(surf.size() - air) / double(surf.size()), 1e-6);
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
[[gauge]]
name = "g"
x = 0.052
y = 0.047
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
  EXPECT_NE(message("[[gauge]]\nname = \"g\"\nx = 0\ny = 0\nmethod = \"top\"\n")
                .find("gauge[0].method: unknown value \"top\"; allowed values: fraction, highest"),
            std::string::npos);
  // A sensor area: on a wall face, for pressure.
  const std::string tank = "[container]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.2]\n";
  EXPECT_NE(message(tank + "[[probe]]\nname = \"a\"\nposition = [0.05, 0.05, 0.05]\n"
                           "diameter = 0.01\n")
                .find("probe[0].diameter: a sensor disc (diameter = 0.01 m) lies on a wall face"),
            std::string::npos);
  EXPECT_NE(message(tank + "[[probe]]\nname = \"a\"\nposition = [0.0, 0.05, 0.05]\n"
                           "diameter = 0.01\nquantity = \"velocity\"\n")
                .find("probe[0].diameter: a sensor area"),
            std::string::npos);
  EXPECT_NE(message("[[probe]]\nname = \"a\"\nposition = [0, 0, 0]\ndiameter = -1\n")
                .find("probe[0].diameter"),
            std::string::npos);
  EXPECT_EQ(message(tank + "[[probe]]\nname = \"a\"\nposition = [0.2, 0.05, 0.05]\n"
                           "diameter = 0.01\n"),
            "no error");
  // The resolved scene round-trips the probe sections.
  const SceneConfig c = parseScene(std::string(kBase) +
                                       "[probes]\nsurge_front = true\n[[probe]]\nname = \"a\"\n"
                                       "position = [0.1, 0.2, 0.3]\nquantity = \"density\"\n"
                                       "[[gauge]]\nname = \"g\"\nx = 1\ny = 2\nz0 = 0.5\n"
                                       "method = \"highest\"\n",
                                   "probe_test.toml");
  const SceneConfig back = parseScene(resolvedSceneToml(c), "resolved.toml");
  ASSERT_EQ(back.probes.size(), 1u);
  ASSERT_EQ(back.gauges.size(), 1u);
  EXPECT_EQ(back.probes[0].quantity, "density");
  EXPECT_EQ(back.probes[0].position[2], 0.3);
  EXPECT_EQ(back.gauges[0].z0, 0.5);
  EXPECT_EQ(back.gauges[0].method, "highest");
  EXPECT_TRUE(back.surge_front);
}

// ---- the backend path (Backend::sampleProbes, backend/probe_query.h) ---------------------------

namespace {

// Random densities, pressures and velocities on the cube, jittered positions: a state in which
// every probe kind reads something (seeded).
void randomise(ParticleStore& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.rho[i] = 1000.0f * (1 + 0.01f * u(rng));
    s.p[i] = 1e4f * (1 + u(rng));
    s.vx[i] = u(rng), s.vy[i] = u(rng), s.vz[i] = u(rng);
    s.x[i] += 1e-3f * u(rng);
    s.z[i] += 1e-3f * u(rng);
  }
}

const char* kEveryKind = R"(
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
[[probe]]
name = "r"
position = [0.1, 0.05, 0.05]
quantity = "density"
[[gauge]]
name = "g"
x = 0.052
y = 0.047
[[gauge]]
name = "top"
x = 0.05
y = 0.05
method = "highest"
)";

void expectSameTerms(const ProbePartial& a, const ProbePartial& b) {
  ASSERT_EQ(a.terms.size(), b.terms.size());
  for (std::size_t k = 0; k < a.terms.size(); ++k) {
    ASSERT_EQ(a.terms[k].size(), b.terms[k].size()) << "point " << k;
    for (std::size_t t = 0; t < a.terms[k].size(); ++t) {
      // Field by field, each value's bits: the 4 padding bytes after the id are indeterminate
      // (a whole-struct memcmp failed under the -O1 sanitizer build).
      const ProbePartial::Term &x = a.terms[k][t], &y = b.terms[k][t];
      EXPECT_EQ(x.id, y.id) << "point " << k << " term " << t;
      EXPECT_EQ(std::memcmp(&x.w, &y.w, sizeof x.w), 0) << "point " << k << " term " << t;
      EXPECT_EQ(std::memcmp(x.q, y.q, sizeof x.q), 0) << "point " << k << " term " << t;
    }
  }
}

}  // namespace

TEST(ProbeRows, RowsInAnyOrderGiveTheReferenceTerms) {
  // A kernel appends (point, id, w, q) rows in whatever order its threads run: spread over the
  // points and sorted by id they are the host reference's terms, bit for bit.
  Scene sc = sceneWith(kEveryKind);
  randomise(sc.particles, 3);
  const ProbeSet set(sc.cfg, sc.phys);
  const ProbePartial ref = evaluateProbes(set.query(), sc.particles);
  std::vector<ProbeRow> rows;
  for (std::size_t k = 0; k < ref.terms.size(); ++k) {
    EXPECT_FALSE(ref.terms[k].empty()) << "point " << k << " reads nothing";
    for (std::size_t t = 0; t < ref.terms[k].size(); ++t) {
      const auto& term = ref.terms[k][t];
      if (t > 0) {
        EXPECT_LT(ref.terms[k][t - 1].id, term.id) << "the reference is sorted by id";
      }
      rows.push_back(ProbeRow{uint32_t(k), term.id, term.w, {term.q[0], term.q[1], term.q[2]}});
    }
  }
  std::shuffle(rows.begin(), rows.end(), std::mt19937(11));
  ProbePartial got = emptyPartial(set.query());
  addProbeRows(got, rows.data(), rows.size());
  expectSameTerms(ref, got);
  ProbePartial none = emptyPartial(set.query());
  addProbeRows(none, nullptr, 0);
  for (const auto& t : none.terms) EXPECT_TRUE(t.empty());
}

TEST(ProbeRows, BoxesHoldEveryContributingParticle) {
  // The CUDA kernel skips a probe whose box (its points grown by 1.01 x 2h) does not hold the
  // particle; the reference tests every point, so a box too small would drop terms.
  Scene sc = sceneWith(kEveryKind);
  randomise(sc.particles, 5);
  const ProbeSet set(sc.cfg, sc.phys);
  const ProbeQuery& q = set.query();
  const ProbePartial ref = evaluateProbes(q, sc.particles);
  std::vector<std::size_t> at_id(sc.particles.size());
  for (std::size_t i = 0; i < sc.particles.size(); ++i) at_id[sc.particles.id[i]] = i;
  ASSERT_EQ(q.groups.size(), sc.cfg.probes.size());
  for (const ProbeGroup& g : q.groups)
    for (uint32_t k = g.first; k < g.first + g.count; ++k)
      for (const auto& t : ref.terms[k]) {
        const std::size_t i = at_id[t.id];
        const double p[3] = {sc.particles.x[i], sc.particles.y[i], sc.particles.z[i]};
        for (int c = 0; c < 3; ++c) {
          EXPECT_GE(p[c], g.lo[c]);
          EXPECT_LE(p[c], g.hi[c]);
        }
      }
}

TEST(ProbeRows, OrderedBitsOrderLikeTheValues) {
  // The device's maxima: atomicMax on 64-bit words that order like the doubles, 0 = none.
  const double inf = std::numeric_limits<double>::infinity();
  const double tiny = std::numeric_limits<double>::denorm_min();
  const std::vector<double> v = {-inf, -1e300, -1.0, -tiny, 0.0, tiny, 1e-300, 1.0, 1.5, 1e300, inf};
  for (std::size_t k = 0; k < v.size(); ++k) {
    EXPECT_GT(orderedBits(v[k]), 0u);
    if (k > 0) {
      EXPECT_LT(orderedBits(v[k - 1]), orderedBits(v[k])) << v[k - 1] << " < " << v[k];
    }
    const double back = fromOrderedBits(orderedBits(v[k]));
    EXPECT_EQ(std::memcmp(&back, &v[k], sizeof back), 0) << v[k];
  }
  EXPECT_EQ(orderedBits(-0.0), orderedBits(0.0));
  EXPECT_FALSE(std::signbit(fromOrderedBits(orderedBits(-0.0))));
  EXPECT_EQ(orderedBits(std::numeric_limits<double>::quiet_NaN()), 0u) << "NaN is no maximum";
  EXPECT_EQ(fromOrderedBits(0), -inf);
}

TEST(ProbeRows, BackendSampleEqualsTheSnapshot) {
  // The CPU backend evaluates its particles in place; a few steps of the cube falling give the
  // same partial and values as the host reference on a snapshot (and a second sample the same).
  Scene sc = sceneWith(kEveryKind);
  setRest(sc);
  const ProbeSet set(sc.cfg, sc.phys);
  Simulation sim(std::move(sc), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  for (int i = 0; i < 3; ++i) sim.step();
  const ProbePartial a = set.evaluateLocal(sim.backend());
  const ProbePartial b = set.evaluateLocal(sim.snapshot());
  expectSameTerms(a, b);
  EXPECT_EQ(a.maxima, b.maxima);
  EXPECT_EQ(a.fraction, b.fraction);
  EXPECT_EQ(a.dev_sum_fixed, b.dev_sum_fixed);
  EXPECT_EQ(a.fluid_count, b.fluid_count);
  EXPECT_EQ(a.fluid_all, b.fluid_all);
  const auto va = set.finish(a), vb = set.evaluate(sim.backend());
  ASSERT_EQ(va.size(), vb.size());
  for (std::size_t k = 0; k < va.size(); ++k)
    EXPECT_EQ(std::memcmp(&va[k], &vb[k], sizeof va[k]), 0) << set.columns()[k];
}
