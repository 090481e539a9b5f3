// Morton keys on exact bit patterns, lookup tables against bit arithmetic, block contiguity.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "core/scene.h"
#include "morton.cuh"

using namespace sph;

TEST(Morton, SpreadBitsExactPatterns) {
  EXPECT_EQ(spreadBits10(0u), 0u);
  EXPECT_EQ(spreadBits10(1u), 1u);
  EXPECT_EQ(spreadBits10(2u), 8u);
  EXPECT_EQ(spreadBits10(0x200u), 1u << 27);
  EXPECT_EQ(spreadBits10(0x3FFu), 0x09249249u);
  EXPECT_EQ(spreadBits10(0x7FFu), 0x09249249u) << "bits above 10 must be ignored";
}

TEST(Morton, EncodeExactPatterns) {
  EXPECT_EQ(mortonEncode(1, 0, 0), 1u);
  EXPECT_EQ(mortonEncode(0, 1, 0), 2u);
  EXPECT_EQ(mortonEncode(0, 0, 1), 4u);
  EXPECT_EQ(mortonEncode(1, 1, 1), 7u);
  EXPECT_EQ(mortonEncode(2, 0, 0), 8u);
  // x = 011, y = 101, z = 110 -> bits: x0->0, x1->3, y0->1, y2->7, z1->5, z2->8
  EXPECT_EQ(mortonEncode(3, 5, 6), 1u + 8u + 2u + 128u + 32u + 256u);
  EXPECT_EQ(mortonEncode(1023, 1023, 1023), 0x3FFFFFFFu);
  EXPECT_EQ(mortonEncode(1023, 0, 0), 0x09249249u);
  EXPECT_EQ(mortonEncode(0, 0, 1023), 0x09249249u << 2);
}

TEST(Morton, TablesMatchBitArithmeticAndDecodeInverts) {
  MortonTables t;
  fillMortonTables(t);
  std::mt19937 rng(7);
  std::uniform_int_distribution<uint32_t> d(0, 1023);
  for (int n = 0; n < 20000; ++n) {
    const uint32_t x = d(rng), y = d(rng), z = d(rng);
    const uint32_t k = mortonEncodeTables(t, x, y, z);
    ASSERT_EQ(k, mortonEncode(x, y, z));
    uint32_t a, b, c;
    mortonDecode(k, a, b, c);
    ASSERT_EQ(a, x);
    ASSERT_EQ(b, y);
    ASSERT_EQ(c, z);
  }
}

TEST(Morton, AlignedBlocksHaveContiguousKeys) {
  for (int s = 0; s <= 4; ++s) {
    const uint32_t w = 1u << s;
    const uint32_t bx = 5, by = 2, bz = 7;  // block coordinates
    std::vector<uint32_t> keys;
    for (uint32_t k = 0; k < w; ++k)
      for (uint32_t j = 0; j < w; ++j)
        for (uint32_t i = 0; i < w; ++i)
          keys.push_back(mortonEncode(bx * w + i, by * w + j, bz * w + k));
    std::sort(keys.begin(), keys.end());
    const uint32_t first = mortonEncode(bx, by, bz) << (3 * s);
    ASSERT_EQ(keys.front(), first) << "s=" << s;
    ASSERT_EQ(keys.back(), first + w * w * w - 1) << "s=" << s;
    for (std::size_t i = 1; i < keys.size(); ++i) ASSERT_EQ(keys[i], keys[i - 1] + 1);
    for (uint32_t k : keys) ASSERT_EQ(blockKeyOf(k, s), mortonEncode(bx, by, bz));
  }
}

TEST(Morton, NeighbourBlockKeysAndGridEdges) {
  const int s = 3;  // 128 blocks per axis
  const uint32_t b = mortonEncode(10, 20, 30);
  EXPECT_EQ(neighbourBlockKey(b, s, 1, 0, 0), mortonEncode(11, 20, 30));
  EXPECT_EQ(neighbourBlockKey(b, s, -1, -1, 1), mortonEncode(9, 19, 31));
  EXPECT_EQ(neighbourBlockKey(mortonEncode(0, 5, 5), s, -1, 0, 0), 0xFFFFFFFFu);
  EXPECT_EQ(neighbourBlockKey(mortonEncode(127, 5, 5), s, 1, 0, 0), 0xFFFFFFFFu);
  EXPECT_NE(neighbourBlockKey(mortonEncode(126, 5, 5), s, 1, 0, 0), 0xFFFFFFFFu);
}

TEST(Morton, FindBlockBinarySearch) {
  const std::vector<uint32_t> keys{2, 5, 9, 100, 101, 4000};
  for (std::size_t i = 0; i < keys.size(); ++i)
    EXPECT_EQ(findBlock(keys.data(), int(keys.size()), keys[i]), int(i));
  for (uint32_t k : {0u, 3u, 6u, 102u, 5000u}) EXPECT_EQ(findBlock(keys.data(), 6, k), -1);
  EXPECT_EQ(findBlock(keys.data(), 0, 2u), -1);
}

TEST(Morton, GridBlocksAreAtLeastTheSupportRadius) {
  for (double support : {0.001, 0.0123, 0.05, 0.3, 2.0}) {
    const GridParams g = makeGrid({0, 0, 0}, {1.6, 0.7, 0.9}, support);
    const double block = double(g.cell) * double(1 << g.block_shift);
    EXPECT_GE(block, support);
    EXPECT_GE(double(g.cell) * 1024.0, 1.6) << "grid must cover the domain";
    if (support * 1024 / 1.6 >= 1.0 && g.block_shift < 10) {
      EXPECT_LT(block, support * 1.0001);
    }
  }
}
