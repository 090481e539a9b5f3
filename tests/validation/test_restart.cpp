// Restart is exact: N steps, checkpoint, a new Simulation restored from the checkpoint runs N
// more, and every particle's position, velocity, density and pressure equals (bitwise) those of
// 2N uninterrupted steps; also with the continuity density, whose rho is state (advanced in the
// next step by the last step's dt, which the checkpoint keeps).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <map>

#include "core/config.h"
#include "core/scene.h"
#include "io/checkpoint.h"
#include "solver/solver.h"

using namespace sph;
namespace fs = std::filesystem;

namespace {

std::unique_ptr<Simulation> makeSim(const SceneConfig& cfg) {
  return std::make_unique<Simulation>(buildScene(cfg), makeCpuBackend(BackendOptions{}),
                                      cfg.max_block_particles);
}

bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

void expectRestartBitwise(std::vector<std::string> sets) {
  constexpr int kSteps = 40;
  const std::string scene = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  sets.insert(sets.begin(), {"particles.spacing=0.05", "output.interval=0"});
  const SceneConfig cfg = loadScene(scene, sets);
  const fs::path dir = fs::temp_directory_path() / ("sph_restart_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / checkpointName(kSteps)).string();

  auto ref = makeSim(cfg);
  ref->initialise();
  for (int i = 0; i < kSteps; ++i) ref->step();
  {
    CheckpointState st;
    st.particles = ref->snapshot();
    st.time = ref->time();
    st.dt = ref->lastDt();
    st.step = ref->stepCount();
    writeCheckpoint(path, st);
  }
  for (int i = 0; i < kSteps; ++i) ref->step();

  const CheckpointState st = readCheckpoint(path);
  auto sim = makeSim(cfg);
  sim->restore(st.particles, st.time, st.step, st.dt);
  sim->initialise();
  EXPECT_EQ(sim->stepCount(), kSteps);
  for (int i = 0; i < kSteps; ++i) sim->step();
  EXPECT_EQ(sim->stepCount(), 2 * kSteps);
  EXPECT_EQ(sim->time(), ref->time());

  const ParticleStore a = ref->snapshot(), b = sim->snapshot();
  ASSERT_EQ(a.size(), b.size());
  std::map<uint32_t, std::size_t> where;
  for (std::size_t i = 0; i < b.size(); ++i) where[b.id[i]] = i;
  ASSERT_EQ(where.size(), b.size());
  std::size_t moved = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    auto it = where.find(a.id[i]);
    ASSERT_NE(it, where.end()) << "id " << a.id[i];
    const std::size_t j = it->second;
    ASSERT_EQ(a.kind[i], b.kind[j]);
    for (auto [u, v] : {std::pair{a.x[i], b.x[j]}, {a.y[i], b.y[j]}, {a.z[i], b.z[j]},
                        {a.vx[i], b.vx[j]}, {a.vy[i], b.vy[j]}, {a.vz[i], b.vz[j]},
                        {a.rho[i], b.rho[j]}, {a.p[i], b.p[j]}})
      ASSERT_TRUE(sameBits(u, v)) << "id " << a.id[i] << ": " << u << " vs " << v;
    moved += a.kind[i] == kFluid && a.vz[i] != 0.0f;
  }
  EXPECT_GT(moved, 0u) << "the water must be moving";
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(Restart, CheckpointedDamBreakContinuesBitwise) { expectRestartBitwise({}); }

TEST(Restart, ContinuityDensityContinuesBitwise) {
  expectRestartBitwise({"sph.density=\"continuity\"", "sph.density_diffusion=\"fourtakas\""});
}

TEST(Restart, RestoreAfterInitialiseIsRejected) {
  const std::string scene = std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml";
  const SceneConfig cfg = loadScene(scene, {"particles.spacing=0.05", "output.interval=0"});
  auto sim = makeSim(cfg);
  sim->initialise();
  EXPECT_THROW(sim->restore(sim->snapshot(), 0, 0), std::logic_error);
}
