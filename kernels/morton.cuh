// Z-order (Morton) keys on the 1024^3 virtual indexing grid (paper section 3.1).
// A key interleaves the 10-bit cell coordinates as ...z1 y1 x1 z0 y0 x0 (x in bit 0), so all
// cells of an aligned power-of-two block of 2^s cells per axis share the key prefix key >> 3s.
// Keys are built from per-axis lookup tables that the paper ORs together; the tables are made
// from spreadBits10 once and held in constant memory on the GPU.
#pragma once

#include "common.cuh"

namespace sph {

constexpr int kGridBits = 10;                  // bits per axis
constexpr uint32_t kGridCells = 1u << kGridBits;  // 1024 cells per axis
constexpr int kKeyBits = 3 * kGridBits;          // 30-bit key

// 0000 0000 00ab cdef ghij -> a00b 00c0 0d00 e00f 00g0 0h00 i00j
SPH_HD uint32_t spreadBits10(uint32_t v) {
  v &= 0x3FFu;
  v = (v | (v << 16)) & 0x030000FFu;
  v = (v | (v << 8)) & 0x0300F00Fu;
  v = (v | (v << 4)) & 0x030C30C3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

// Inverse of spreadBits10: gathers every third bit starting at bit 0.
SPH_HD uint32_t compactBits10(uint32_t v) {
  v &= 0x09249249u;
  v = (v | (v >> 2)) & 0x030C30C3u;
  v = (v | (v >> 4)) & 0x0300F00Fu;
  v = (v | (v >> 8)) & 0x030000FFu;
  v = (v | (v >> 16)) & 0x000003FFu;
  return v;
}

// Reference encoder (bit arithmetic); the hot paths use the lookup tables below.
SPH_HD uint32_t mortonEncode(uint32_t ix, uint32_t iy, uint32_t iz) {
  return spreadBits10(ix) | (spreadBits10(iy) << 1) | (spreadBits10(iz) << 2);
}

SPH_HD void mortonDecode(uint32_t key, uint32_t& ix, uint32_t& iy, uint32_t& iz) {
  ix = compactBits10(key);
  iy = compactBits10(key >> 1);
  iz = compactBits10(key >> 2);
}

// Per-axis lookup tables: table[axis][i] = spreadBits10(i) << axis (paper 3.1, Figure 3).
struct MortonTables {
  uint32_t t[3][kGridCells];
};

inline void fillMortonTables(MortonTables& tables) {
  for (uint32_t i = 0; i < kGridCells; ++i) {
    for (int a = 0; a < 3; ++a) tables.t[a][i] = spreadBits10(i) << a;
  }
}

SPH_HD uint32_t mortonEncodeTables(const MortonTables& tables, uint32_t ix, uint32_t iy,
                                   uint32_t iz) {
  return tables.t[0][ix] | tables.t[1][iy] | tables.t[2][iz];
}

// The virtual grid: origin, inverse cell size, and the block shift s (blocks of 2^s cells).
struct GridParams {
  Vec3 origin;
  float cell;       // cell edge (m)
  float inv_cell;   // 1 / cell
  int block_shift;  // s: a block is 2^s cells per axis, 2^s * cell >= support radius
};

// Cell coordinate along one axis, clamped to the grid (escapes are caught by the guards).
SPH_HD uint32_t cellCoord(float x, float origin, float inv_cell) {
  float c = (x - origin) * inv_cell;
  if (!(c >= 0.0f)) return 0u;  // also catches NaN
  if (c >= float(kGridCells - 1)) return kGridCells - 1;
  return uint32_t(c);
}

SPH_HD uint32_t particleKey(const MortonTables& tables, const GridParams& g, Vec3 p) {
  return mortonEncodeTables(tables, cellCoord(p.x, g.origin.x, g.inv_cell),
                            cellCoord(p.y, g.origin.y, g.inv_cell),
                            cellCoord(p.z, g.origin.z, g.inv_cell));
}

SPH_HD uint32_t blockKeyOf(uint32_t key, int block_shift) { return key >> (3 * block_shift); }

// Key of the block offset by (dx, dy, dz) from block_key, or UINT32_MAX when that block would
// lie outside the grid. Block keys are Morton codes of the block coordinates.
SPH_HD uint32_t neighbourBlockKey(uint32_t block_key, int block_shift, int dx, int dy, int dz) {
  uint32_t bx, by, bz;
  mortonDecode(block_key, bx, by, bz);
  const int nb = int(kGridCells >> block_shift);
  const int x = int(bx) + dx, y = int(by) + dy, z = int(bz) + dz;
  if (x < 0 || y < 0 || z < 0 || x >= nb || y >= nb || z >= nb) return 0xFFFFFFFFu;
  return mortonEncode(uint32_t(x), uint32_t(y), uint32_t(z));
}

// Lower-bound binary search over the sorted list of occupied block keys; returns the index of
// `key` or -1. Used to find the 27 neighbour blocks without any dense grid.
SPH_HD int findBlock(const uint32_t* block_keys, int num_blocks, uint32_t key) {
  int lo = 0, hi = num_blocks;
  while (lo < hi) {
    const int mid = (lo + hi) >> 1;
    if (block_keys[mid] < key) lo = mid + 1;
    else hi = mid;
  }
  return (lo < num_blocks && block_keys[lo] == key) ? lo : -1;
}

}  // namespace sph

namespace sph {

// The t-th (0..26) of the 27 blocks around block_key, in the fixed order dx fastest, then dy,
// then dz. Writes the particle range [begin, end) of that block (empty when it is unoccupied or
// off the grid). Every backend visits neighbours in this order, so sums run in the same order.
SPH_HD void neighbourRange(const uint32_t* block_keys, const uint32_t* block_start, int num_blocks,
                           uint32_t block_key, int block_shift, int t, uint32_t& begin,
                           uint32_t& end) {
  const int dx = t % 3 - 1, dy = (t / 3) % 3 - 1, dz = t / 9 - 1;
  const uint32_t nk = neighbourBlockKey(block_key, block_shift, dx, dy, dz);
  begin = end = 0;
  if (nk == 0xFFFFFFFFu) return;
  const int b = findBlock(block_keys, num_blocks, nk);
  if (b < 0) return;
  begin = block_start[b];
  end = block_start[b + 1];
}

}  // namespace sph
