// CUDA backend reliability: (1) checkpoint/restart continues bitwise (N steps, checkpoint file
// written and read back, N more steps == 2N uninterrupted, every array compared exactly);
// (2) a block holding many times N particles loses no neighbour in the density kernel
// (tests/common/block_overflow.h). Skips without a GPU; SPH_REQUIRE_GPU=1 makes that a failure.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "../common/block_overflow.h"
#include "core/config.h"
#include "core/scene.h"
#include "io/checkpoint.h"
#include "solver/solver.h"

#include "need_gpu.h"

namespace sph {
namespace {


std::unique_ptr<Backend> cuda(int n_max) {
  BackendOptions opt;
  opt.max_block_particles = n_max;
  std::string why;
  auto b = makeCudaBackend(opt, &why);
  if (!b) throw std::runtime_error("makeCudaBackend: " + why);
  return b;
}

// Arrays of s permuted into id order.
ParticleStore byId(ParticleStore s) {
  std::vector<uint32_t> perm(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) perm[s.id[i]] = uint32_t(i);
  s.permute(perm);
  return s;
}

template <typename T>
bool sameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(GpuReliability, RestartFromCheckpointIsBitwiseOnCuda) {
  SPH_NEED_GPU();
  const SceneConfig cfg = loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml",
                                    {"particles.spacing=0.03"});
  const int kHalf = 150;
  Simulation whole(buildScene(cfg), cuda(cfg.max_block_particles), cfg.max_block_particles);
  whole.initialise();
  for (int k = 0; k < 2 * kHalf; ++k) whole.step();

  Simulation first(buildScene(cfg), cuda(cfg.max_block_particles), cfg.max_block_particles);
  first.initialise();
  for (int k = 0; k < kHalf; ++k) first.step();
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("sph_gpu_restart_" + std::to_string(getpid()) + ".h5"))
                               .string();
  CheckpointState st;
  st.particles = first.snapshot();
  st.time = first.time();
  st.dt = first.lastDt();
  st.step = first.stepCount();
  st.scene_hash = "test";
  writeCheckpoint(path, st);
  CheckpointState back = readCheckpoint(path);
  std::remove(path.c_str());

  Simulation second(buildScene(cfg), cuda(cfg.max_block_particles), cfg.max_block_particles);
  second.restore(std::move(back.particles), back.time, back.step, back.dt);
  second.initialise();
  for (int k = 0; k < kHalf; ++k) second.step();

  ASSERT_EQ(second.stepCount(), whole.stepCount());
  EXPECT_EQ(second.time(), whole.time());
  const ParticleStore a = byId(whole.snapshot()), b = byId(second.snapshot());
  EXPECT_TRUE(sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z)) << "positions differ";
  EXPECT_TRUE(sameBits(a.vx, b.vx) && sameBits(a.vy, b.vy) && sameBits(a.vz, b.vz)) << "velocities differ";
  EXPECT_TRUE(sameBits(a.rho, b.rho) && sameBits(a.p, b.p)) << "density/pressure differ";
  EXPECT_TRUE(sameBits(a.kind, b.kind));
}

TEST(GpuReliability, DensityEqualsBruteForceWhenABlockHoldsManyTimesN) {
  SPH_NEED_GPU();
  // 1e-5: the device sums contract into FMA (see test_gpu_backend.cpp); a dropped neighbour
  // changes the clump's densities by ~3e-4.
  for (int N : {8, 32, 128}) {
    auto b = cuda(N);
    test_support::checkOverflowDensity(*b, N, 3000, 1e-5);
  }
}

}  // namespace
}  // namespace sph
