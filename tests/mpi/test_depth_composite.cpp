// Depth compositing (src/render/depth_composite.h) at 1-4 ranks against a serial reference:
// every rank's image gathered on rank 0 and each pixel's lexicographic minimum of (depth, rank)
// taken there. Depths come from a small set, so ties are frequent; sizes include 0, 1 and sizes
// that the rank count does not divide.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstring>
#include <random>
#include <stdexcept>
#include <vector>

#include "render/depth_composite.h"

namespace sph {
namespace {

int rankOf() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int sizeOf() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

std::vector<DepthPixel> randomImage(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  const float depths[] = {1.0f, 1.5f, 2.0f, 1.0e20f, 3.0e38f};
  std::vector<DepthPixel> img(n);
  for (auto& p : img) {
    p.depth = depths[rng() % 5];
    p.rgba = uint32_t(rng());
  }
  return img;
}

// Rank 0: the reference composite of every rank's image (empty elsewhere).
std::vector<DepthPixel> serialReference(const std::vector<DepthPixel>& mine) {
  const int rank = rankOf(), size = sizeOf();
  const std::size_t n = mine.size();
  std::vector<DepthPixel> all(rank == 0 ? n * std::size_t(size) : 0);
  MPI_Gather(mine.data(), int(n * sizeof(DepthPixel)), MPI_BYTE, all.data(),
             int(n * sizeof(DepthPixel)), MPI_BYTE, 0, MPI_COMM_WORLD);
  if (rank != 0) return {};
  std::vector<DepthPixel> out(all.begin(), all.begin() + std::ptrdiff_t(n));
  for (int r = 1; r < size; ++r)
    for (std::size_t i = 0; i < n; ++i)
      if (all[std::size_t(r) * n + i].depth < out[i].depth) out[i] = all[std::size_t(r) * n + i];
  return out;
}

void expectSame(const std::vector<DepthPixel>& a, const std::vector<DepthPixel>& b,
                const char* what, std::size_t n) {
  ASSERT_EQ(a.size(), b.size()) << what << ", " << n << " pixels";
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].depth, b[i].depth) << what << ", pixel " << i << " of " << n;
    ASSERT_EQ(a[i].rgba, b[i].rgba) << what << ", pixel " << i << " of " << n;
  }
}

TEST(DepthComposite, MatchesSerialReference) {
  const int rank = rankOf(), size = sizeOf();
  const bool pow2 = (size & (size - 1)) == 0;
  for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(7), std::size_t(1000),
                        std::size_t(160 * 120)}) {
    const std::vector<DepthPixel> mine = randomImage(n, 1234u + 17u * unsigned(rank) + unsigned(n));
    const std::vector<DepthPixel> ref = serialReference(mine);
    expectSame(compositeDepth(mine, MPI_COMM_WORLD, DepthCompositing::DirectSend),
               ref, "direct send", n);
    expectSame(compositeDepth(mine, MPI_COMM_WORLD, DepthCompositing::Automatic),
               ref, "automatic", n);
    if (pow2)
      expectSame(compositeDepth(mine, MPI_COMM_WORLD, DepthCompositing::BinarySwap),
                 ref, "binary swap", n);
  }
}

TEST(DepthComposite, BinarySwapNeedsPowerOfTwo) {
  const int size = sizeOf();
  const std::vector<DepthPixel> mine = randomImage(10, 1);
  if ((size & (size - 1)) == 0) {
    EXPECT_NO_THROW(compositeDepth(mine, MPI_COMM_WORLD, DepthCompositing::BinarySwap));
  } else {
    EXPECT_THROW(compositeDepth(mine, MPI_COMM_WORLD, DepthCompositing::BinarySwap),
                 std::invalid_argument);
  }
  EXPECT_EQ(resolveCompositing(DepthCompositing::Automatic, 4), DepthCompositing::BinarySwap);
  EXPECT_EQ(resolveCompositing(DepthCompositing::Automatic, 3), DepthCompositing::DirectSend);
  EXPECT_EQ(resolveCompositing(DepthCompositing::Automatic, 1), DepthCompositing::BinarySwap);
}

}  // namespace
}  // namespace sph
