// Emitters (core/emitters.h, solver/emission.h) and domain.outflow: the nozzle lattice and its
// flow rate, the layer times, the emitted records, the scene keys' checks, and the one-rank staged
// redistribution of open scenes against the plain sort.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>
#include <string>

#include "backend/cpu/cpu_neighbours.h"
#include "core/config.h"
#include "core/emitters.h"
#include "core/scene.h"
#include "solver/emission.h"
#include "solver/solver.h"

using namespace sph;

namespace {

// A basin with a jet; extra lines are appended to the [[emitter]] table.
std::string jetScene(const std::string& emitter = "radius = 0.025\nspeed = 1.5\n",
                     const std::string& more = "") {
  return "[domain]\nmin = [-0.1, -0.1, -0.1]\nmax = [0.3, 0.3, 0.5]\n"
         "[particles]\nspacing = 0.01\n"
         "[container]\nmin = [0, 0, 0]\nmax = [0.2, 0.2, 0.3]\n"
         "[[emitter]]\nposition = [0.1, 0.1, 0.25]\ndirection = [0, 0, -1]\n" +
         emitter + more;
}

std::string errorOf(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    parseScene(text, "jet.toml", sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

TEST(Nozzle, CircleAndRectangleLattices) {
  const double dx = 0.01;
  Emitter e;
  e.direction = {0, 0, -1};
  e.radius = 2.5 * dx;  // the 5 x 5 square of offsets -2..2 dx, corners (8 dx^2 > 6.25 dx^2) out
  e.speed = 2;
  NozzleLattice L = nozzleLattice(e, dx);
  EXPECT_EQ(L.perLayer(), 21u);
  EXPECT_EQ(L.e1, (Vec3d{1, 0, 0}));  // a vertical jet: width along x, height along y
  EXPECT_EQ(L.e2, (Vec3d{0, 1, 0}));
  std::set<std::pair<long, long>> cells;
  for (const auto& o : L.offsets) {
    EXPECT_LE(o[0] * o[0] + o[1] * o[1], e.radius * e.radius * (1 + 1e-9));
    const double i = o[0] / dx, j = o[1] / dx;
    EXPECT_NEAR(i, std::round(i), 1e-9) << "offsets on the lattice";
    EXPECT_NEAR(j, std::round(j), 1e-9);
    cells.insert({std::lround(i), std::lround(j)});
  }
  EXPECT_EQ(cells.size(), 21u) << "distinct points";
  EXPECT_DOUBLE_EQ(L.period, dx / 2.0);
  EXPECT_NEAR(L.volume_flow_rate, 21 * dx * dx * 2.0, 1e-15);
  // An even side: offsets +-0.5, +-1.5 dx (radius 2 dx: the 4 x 4 square less its 4 corners).
  e.radius = 2.0 * dx;
  EXPECT_EQ(nozzleLattice(e, dx).perLayer(), 12u);
  // A rectangle across a horizontal jet: width along y (horizontal), height along z.
  Emitter r;
  r.direction = {1, 0, 0};
  r.width = 0.05;
  r.height = 0.03;
  r.volume_flow_rate = 1e-3;
  L = nozzleLattice(r, dx);
  EXPECT_EQ(L.perLayer(), 15u);
  EXPECT_NEAR(std::abs(L.e1[1]), 1.0, 1e-12);
  EXPECT_NEAR(L.e2[2], 1.0, 1e-12);
  double ymin = 1, ymax = -1, zmin = 1, zmax = -1, sa = 0, sb = 0;
  for (std::size_t j = 0; j < L.perLayer(); ++j) {
    const Vec3d p = L.point(r, j);
    EXPECT_NEAR(p[0], 0.0, 1e-15) << "all in the exit plane";
    ymin = std::min(ymin, p[1]), ymax = std::max(ymax, p[1]);
    zmin = std::min(zmin, p[2]), zmax = std::max(zmax, p[2]);
    sa += L.offsets[j][0], sb += L.offsets[j][1];
  }
  EXPECT_NEAR(ymax - ymin, 4 * dx, 1e-12);
  EXPECT_NEAR(zmax - zmin, 2 * dx, 1e-12);
  EXPECT_NEAR(sa, 0.0, 1e-12) << "centred on the axis";
  EXPECT_NEAR(sb, 0.0, 1e-12);
  // The flow rate sets the speed through the lattice's cross-section: Q = n dx^2 U.
  EXPECT_NEAR(L.speed, 1e-3 / (15 * dx * dx), 1e-12);
  EXPECT_NEAR(L.volume_flow_rate, 1e-3, 1e-15);
  // An oblique jet: an orthonormal frame with d.
  Emitter o = r;
  o.direction = {1, -2, -0.5};
  L = nozzleLattice(o, dx);
  EXPECT_NEAR(dot(L.d, L.d), 1, 1e-12);
  EXPECT_NEAR(dot(L.e1, L.e1), 1, 1e-12);
  EXPECT_NEAR(dot(L.e2, L.e2), 1, 1e-12);
  EXPECT_NEAR(dot(L.d, L.e1), 0, 1e-12);
  EXPECT_NEAR(dot(L.d, L.e2), 0, 1e-12);
  EXPECT_NEAR(dot(L.e1, L.e2), 0, 1e-12);
  EXPECT_NEAR(L.e1[2], 0, 1e-12) << "e1 horizontal";
  EXPECT_GT(L.e2[2], 0) << "e2 upwards";
}

TEST(Nozzle, LayerTimesAndStop) {
  Emitter e;
  e.radius = 0.02;
  e.speed = 1.0;
  e.start = 0.1;
  e.stop = 0.2;
  const NozzleLattice L = nozzleLattice(e, 0.01);  // a layer every 10 ms from 0.1 s
  EXPECT_EQ(layersBy(e, L, 0.0999), 0);
  EXPECT_EQ(layersBy(e, L, 0.1), 1);
  EXPECT_EQ(layersBy(e, L, 0.1 + 2.5 * L.period), 3);
  EXPECT_EQ(layersBy(e, L, 0.5), 10) << "t_k < stop: layers 0..9";
  e.stop = 0;
  EXPECT_EQ(layersBy(e, L, 1.1 - 1e-12), 100);
}

TEST(Emission, RecordsOnTheLatticeWithUniqueIdsAfterTheScene) {
  const SceneConfig cfg = parseScene(jetScene("radius = 0.025\nspeed = 1.5\nstop = 0.05\n"), "j.toml");
  const Scene scene = buildScene(cfg);
  ASSERT_EQ(scene.n_fluid, 0u) << "a scene of walls only: the jet brings the water";
  ASSERT_EQ(scene.nozzles.size(), 1u);
  const NozzleLattice& L = scene.nozzles[0];
  ASSERT_EQ(L.perLayer(), 21u);
  MortonTables tables;
  fillMortonTables(tables);
  EmitterState st = initialEmitterState(scene);
  EXPECT_EQ(st.next_id, scene.particles.size());
  Domain::Arrivals out;
  // Three layers are due at t = 2.5 periods: t_0 = 0, t_1 = P, t_2 = 2P.
  const double t = 2.5 * L.period;
  emitLayers(scene, tables, t, 7, st, out);
  ASSERT_EQ(out.records.size(), 63u);
  EXPECT_EQ(st.layers[0], 3);
  EXPECT_EQ(st.emitted, 63u);
  EXPECT_EQ(st.next_id, scene.particles.size() + 63);
  for (std::size_t k = 0; k < out.records.size(); ++k) {
    const ParticleRecord& r = out.records[k];
    const std::size_t layer = k / 21, j = k % 21;
    EXPECT_EQ(r.id, scene.particles.size() + k);
    const Vec3d p = L.point(cfg.emitters[0], j);
    const double travelled = 1.5 * (t - double(layer) * L.period);
    EXPECT_EQ(r.x, float(p[0]));
    EXPECT_EQ(r.y, float(p[1]));
    EXPECT_EQ(r.z, float(p[2] - travelled));
    EXPECT_EQ(r.vz, -1.5f);
    EXPECT_EQ(r.vx, 0.0f);
    EXPECT_EQ(r.kind, uint32_t(kFluid));
    EXPECT_EQ(r.mass, float(scene.fluid_mass));
    EXPECT_EQ(r.rho, float(cfg.rest_density));
    EXPECT_EQ(r.p, 0.0f);
    EXPECT_EQ(out.keys[k],
              sortKey(particleKey(tables, scene.phys.grid, Vec3{r.x, r.y, r.z}), r.id));
  }
  // Layers one spacing apart along the jet.
  EXPECT_NEAR(out.records[0].z - out.records[21].z, -0.01, 1e-6);
  // Nothing new before the next layer time; the stop (0.05 s = 3.3 periods at 15 ms... ) holds.
  emitLayers(scene, tables, 2.9 * L.period, 8, st, out);
  EXPECT_EQ(out.records.size(), 63u);
  emitLayers(scene, tables, 1.0, 9, st, out);
  EXPECT_EQ(st.layers[0], layersBy(cfg.emitters[0], L, 1.0));
  EXPECT_EQ(out.records.size(), std::size_t(21 * layersBy(cfg.emitters[0], L, 1.0)));
}

TEST(Emission, JetSpeedSetsTheSoundSpeed) {
  // No fluid box: eos.max_speed (auto) is the jet's speed plus its fall to the domain's floor.
  const Scene s = buildScene(parseScene(jetScene(), "j.toml"));
  const double fall = 0.25 - (-0.1);
  EXPECT_NEAR(s.max_speed, std::sqrt(1.5 * 1.5 + 2 * 9.81 * fall), 1e-9);
}

TEST(EmitterKeys, BadValuesNameTheirKey) {
  struct Case {
    std::string emitter, more, key, fragment;
  };
  const std::vector<Case> cases{
      {"radius = 0.02\n", "", "emitter[0].speed", "exactly one of"},
      {"radius = 0.02\nspeed = 1\nvolume_flow_rate = 0.001\n", "", "emitter[0].speed",
       "exactly one of"},
      {"speed = 1\n", "", "emitter[0].radius", "no size"},
      {"radius = 0.02\nwidth = 0.05\nheight = 0.05\nspeed = 1\n", "", "emitter[0].radius",
       "not both"},
      {"width = 0.05\nspeed = 1\n", "", "emitter[0].height", "both"},
      {"radius = 0.004\nspeed = 1\n", "", "emitter[0].radius", "no lattice point"},
      {"radius = 0.02\nspeed = 1\nstart = 0.5\nstop = 0.2\n", "", "emitter[0].stop",
       "must be after start"},
      {"radius = 0.02\nspeed = -1\n", "", "emitter[0].speed", "out of range"},
      {"radius = 0.02\nspeed = 1\nnozzle = 2\n", "", "emitter[0].nozzle", "unknown key"},
      {"radius = 0.02\nspeed = 1\nradius_ = 1\n", "", "emitter[0].radius_", "did you mean"},
      {"radius = 20\nspeed = 1\n", "", "emitter[0].radius", "more than the limit"},
  };
  for (const Case& c : cases) {
    const std::string msg = errorOf(jetScene(c.emitter, c.more));
    EXPECT_NE(msg.find(c.key), std::string::npos) << c.emitter << " -> " << msg;
    EXPECT_NE(msg.find(c.fragment), std::string::npos) << c.emitter << " -> " << msg;
    EXPECT_NE(msg.find("jet.toml"), std::string::npos) << msg;
  }
  const std::string ok = jetScene();
  EXPECT_EQ(errorOf(ok), "");
  // Geometry: the nozzle outside the domain, in the container's walls, inside an obstacle.
  auto at = [&](const std::string& pos) {
    return errorOf(ok, {"emitter[0].position=" + pos});
  };
  EXPECT_NE(at("[0.29, 0.1, 0.25]").find("emitter[0].position"), std::string::npos);
  EXPECT_NE(at("[0.29, 0.1, 0.25]").find("outside the domain"), std::string::npos);
  EXPECT_NE(at("[0.21, 0.1, 0.1]").find("container's walls"), std::string::npos);
  EXPECT_EQ(at("[0.1, 0.1, 0.1]"), "") << "inside the basin is fine";
  // Outside the container: its faces would pull the particles in, unless the open top lets
  // fluid go (domain.outflow = "remove").
  EXPECT_NE(at("[0.26, 0.1, 0.1]").find("outside the container"), std::string::npos);
  EXPECT_EQ(errorOf(ok, {"emitter[0].position=[0.26, 0.1, 0.1]", "domain.outflow=\"remove\""}), "");
  EXPECT_NE(errorOf(ok, {"emitter[0].position=[0.26, 0.1, 0.1]", "domain.outflow=\"remove\"",
                         "container.open_top=false"})
                .find("outside the container"),
            std::string::npos);
  const std::string obst = errorOf(ok + "[[obstacle]]\nmin = [0.05, 0.05, 0.2]\nmax = [0.15, 0.15, 0.28]\n");
  EXPECT_NE(obst.find("inside obstacle[0]"), std::string::npos) << obst;
  EXPECT_NE(errorOf(ok, {"emitter[0].direction=[0,0,0]"}).find("zero length"), std::string::npos);
  EXPECT_NE(errorOf(ok, {"domain.outflow=\"drain\""}).find("domain.outflow"), std::string::npos);
  // No water at all.
  const std::string none = errorOf(
      "[domain]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n[particles]\nspacing = 0.1\n");
  EXPECT_NE(none.find("[[emitter]]"), std::string::npos) << none;
}

TEST(EmitterKeys, ResolvedSceneRoundTripsAndOldHashesHold) {
  const SceneConfig a = parseScene(jetScene("width = 0.04\nheight = 0.02\nvolume_flow_rate = 2e-4\n"
                                            "start = 0.1\nstop = 0.3\n",
                                            "[[emitter]]\nposition = [0.05, 0.05, 0.2]\n"
                                            "direction = [1, 0, 0]\nradius = 0.02\nspeed = 2\n"),
                                   "j.toml", {"domain.outflow=\"remove\""});
  const std::string text = resolvedSceneToml(a);
  const SceneConfig b = parseScene(text, "resolved.toml");
  EXPECT_EQ(resolvedSceneToml(b), text);
  ASSERT_EQ(b.emitters.size(), 2u);
  EXPECT_EQ(b.emitters[0].volume_flow_rate, 2e-4);
  EXPECT_EQ(b.emitters[0].stop, 0.3);
  EXPECT_EQ(b.emitters[1].direction, (Vec3d{1, 0, 0}));
  EXPECT_EQ(b.outflow, "remove");
  EXPECT_TRUE(b.openScene());
  // A closed scene's restart hash leaves domain.outflow out while it is the default (as
  // format-4 checkpoints recorded it); a scene that sets it keeps it.
  const SceneConfig dam = loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml");
  EXPECT_EQ(resolvedSceneToml(dam, true).find("outflow"), std::string::npos);
  EXPECT_NE(resolvedSceneToml(dam).find("outflow = \"stop\""), std::string::npos);
  EXPECT_FALSE(dam.openScene());
  EXPECT_NE(resolvedSceneToml(a, true).find("outflow = \"remove\""), std::string::npos);
}

// One rank, open scene: the staged path (owners, arrivals, the compacting sort) gives the plain
// sort's order and block list bitwise; with outflow, what left the domain is gone and counted.
TEST(OpenScene, StagedSortEqualsThePlainSortAndDropsOutflow) {
  SceneConfig cfg = loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml",
                              {"particles.spacing=0.05", "domain.outflow=\"remove\""});
  const Scene scene = buildScene(cfg);
  ParticleStore s = scene.particles;
  // Scramble the order and move three fluid particles out of the domain.
  std::vector<uint32_t> perm(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) perm[i] = uint32_t((i * 7919) % s.size());
  s.permute(perm);
  std::vector<uint32_t> gone;
  for (std::size_t i = 0, moved = 0; i < s.size() && moved < 3; ++i)
    if (s.kind[i] == kFluid && i % 5 == 0) {
      s.z[i] = float(cfg.domain.max[2]) + 0.01f * float(moved + 1);
      gone.push_back(s.id[i]);
      ++moved;
    }
  ParticleStore kept;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (std::find(gone.begin(), gone.end(), s.id[i]) == gone.end()) kept.pushRecord(s.record(i));
  auto plain = makeCpuBackend(BackendOptions{}), staged = makeCpuBackend(BackendOptions{});
  plain->setParams(scene.phys, scene.surf);
  staged->setParams(scene.phys, scene.surf);
  plain->upload(kept);
  plain->buildNeighbours();
  staged->upload(s);
  Domain d(MPI_COMM_NULL);
  d.setOpen(true);
  d.redistribute(*staged, 1e9, 0);
  EXPECT_EQ(d.removedLocal(), 3u);
  EXPECT_EQ(staged->ownedCount(), kept.size());
  ParticleStore a, b;
  plain->download(a);
  staged->download(b);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const ParticleRecord ra = a.record(i), rb = b.record(i);
    ASSERT_EQ(std::memcmp(&ra, &rb, sizeof ra), 0) << "particle " << i;
  }
  const BlockList la = plain->blockList(), lb = staged->blockList();
  EXPECT_EQ(la.keys, lb.keys);
  EXPECT_EQ(la.block_keys, lb.block_keys);
  EXPECT_EQ(la.block_start, lb.block_start);
  EXPECT_EQ(la.piece_start, lb.piece_start);
  EXPECT_EQ(la.piece_count, lb.piece_count);
  // Arrivals join in (key, id) order too.
  Domain::Arrivals arr;
  ParticleRecord r = kept.record(0);
  r.id = 1000000;
  r.x += 0.001f;
  arr.records.push_back(r);
  d.redistribute(*staged, 1e9, 1, &arr);
  EXPECT_EQ(staged->ownedCount(), kept.size() + 1);
  kept.pushRecord(r);
  plain->upload(kept);
  plain->buildNeighbours();
  plain->download(a);
  staged->download(b);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a.id[i], b.id[i]) << i;
}

// A closed scene run as an open one (outflow = "remove" where nothing leaves): bitwise the same
// steps as the plain path, so the staged path costs nothing in results.
TEST(OpenScene, DamBreakWithOutflowIsBitwiseTheClosedRun) {
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  const SceneConfig closed = loadScene(path, {"particles.spacing=0.05"});
  const SceneConfig open = loadScene(path, {"particles.spacing=0.05", "domain.outflow=\"remove\""});
  Simulation a(buildScene(closed), makeCpuBackend(BackendOptions{}));
  Simulation b(buildScene(open), makeCpuBackend(BackendOptions{}));
  for (int i = 0; i < 60; ++i) {
    a.step();
    b.step();
  }
  EXPECT_EQ(a.time(), b.time());
  EXPECT_EQ(b.removedCount(), 0u);
  const ParticleStore sa = a.snapshot(), sb = b.snapshot();
  ASSERT_EQ(sa.size(), sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    const ParticleRecord ra = sa.record(i), rb = sb.record(i);
    ASSERT_EQ(std::memcmp(&ra, &rb, sizeof ra), 0) << "particle " << i;
  }
}
