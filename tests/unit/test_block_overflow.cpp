// CPU backend: a block with many times N particles loses no neighbour (tests/common/block_overflow.h).
#include "../common/block_overflow.h"

using namespace sph;

TEST(BlockOverflow, CpuDensityEqualsBruteForceWhenABlockHoldsManyTimesN) {
  for (int N : {8, 16, 64}) {
    BackendOptions opt;
    opt.max_block_particles = N;
    auto b = makeCpuBackend(opt);
    test_support::checkOverflowDensity(*b, N, 3000, 2e-5);
  }
}
