#include "backend/cpu/cpu_neighbours.h"

#include <algorithm>
#include <numeric>

#include "halo_select.cuh"

namespace sph {

void computeKeys(const MortonTables& tables, const GridParams& grid, const ParticleStore& s,
                 std::vector<uint32_t>& keys) {
  const std::size_t n = s.size();
  keys.resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    keys[i] = particleKey(tables, grid, Vec3{s.x[i], s.y[i], s.z[i]});
}

std::vector<uint32_t> sortOrder(const std::vector<uint32_t>& keys) {
  // LSD radix sort, 3 passes of 10 bits (stable, like the GPU's radix sort).
  const std::size_t n = keys.size();
  std::vector<uint32_t> idx(n), tmp(n);
  std::iota(idx.begin(), idx.end(), 0u);
  std::vector<std::size_t> count(1024 + 1);
  for (int pass = 0; pass < 3; ++pass) {
    const int shift = 10 * pass;
    std::fill(count.begin(), count.end(), 0);
    for (std::size_t i = 0; i < n; ++i) ++count[((keys[idx[i]] >> shift) & 1023u) + 1];
    for (std::size_t d = 1; d <= 1024; ++d) count[d] += count[d - 1];
    for (std::size_t i = 0; i < n; ++i) tmp[count[(keys[idx[i]] >> shift) & 1023u]++] = idx[i];
    idx.swap(tmp);
  }
  return idx;
}

std::vector<uint32_t> sortOrder(const std::vector<uint32_t>& keys, const std::vector<uint32_t>& ids) {
  // Stable key sort, then runs of equal keys (a few particles in one cell) ordered by id: the
  // order is then a function of (key, id) alone, not of the previous order, so every MPI rank
  // sorts its owned + ghost particles exactly as the whole set is sorted on one rank.
  std::vector<uint32_t> idx = sortOrder(keys);
  const std::size_t n = idx.size();
  for (std::size_t a = 0; a < n;) {
    std::size_t b = a + 1;
    while (b < n && keys[idx[b]] == keys[idx[a]]) ++b;
    if (b - a > 1)
      std::sort(idx.begin() + a, idx.begin() + b,
                [&](uint32_t u, uint32_t v) { return ids[u] < ids[v]; });
    a = b;
  }
  return idx;
}

std::vector<uint32_t> mergeSortedRuns(const std::vector<uint32_t>& keys,
                                      const std::vector<uint32_t>& ids, std::size_t o,
                                      std::size_t n) {
  // [0, o) is in (key, id) order already; [o, n) is sorted alone, then the two runs merged by
  // (key, id), which is distinct per particle: the order one sort of both gives.
  const std::vector<uint32_t> bk(keys.begin() + std::ptrdiff_t(o), keys.begin() + std::ptrdiff_t(n));
  const std::vector<uint32_t> bi(ids.begin() + std::ptrdiff_t(o), ids.begin() + std::ptrdiff_t(n));
  const std::vector<uint32_t> border = sortOrder(bk, bi);
  std::vector<uint32_t> perm;
  perm.reserve(n);
  std::size_t a = 0, b = 0;
  auto sk = [&](std::size_t i) { return sortKeyHD(keys[i], ids[i]); };
  while (a < o || b < border.size()) {
    const bool take_a = b == border.size() || (a < o && sk(a) < sk(o + border[b]));
    perm.push_back(take_a ? uint32_t(a++) : uint32_t(o + border[b++]));
  }
  return perm;
}

void buildBlockList(const std::vector<uint32_t>& keys, int shift, int max_per_piece,
                    BlockList& out) {
  out.keys = keys;
  out.block_keys.clear();
  out.block_start.clear();
  out.piece_start.clear();
  out.piece_count.clear();
  out.piece_block.clear();
  const std::size_t n = keys.size();
  for (std::size_t i = 0; i < n; ++i) {
    const uint32_t bk = blockKeyOf(keys[i], shift);
    if (i == 0 || bk != out.block_keys.back()) {
      out.block_keys.push_back(bk);
      out.block_start.push_back(uint32_t(i));
    }
  }
  out.block_start.push_back(uint32_t(n));
  const std::size_t nb = out.block_keys.size();
  for (std::size_t b = 0; b < nb; ++b) {
    for (uint32_t s = out.block_start[b]; s < out.block_start[b + 1]; s += max_per_piece) {
      out.piece_start.push_back(s);
      out.piece_count.push_back(std::min<uint32_t>(max_per_piece, out.block_start[b + 1] - s));
      out.piece_block.push_back(uint32_t(b));
    }
  }
}

}  // namespace sph
