#include "dist/halo.h"

#include <algorithm>
#include <utility>

#include "morton.cuh"

namespace sph {

void Halo::build(const Decomposition& d, const std::vector<std::uint32_t>& owned_keys,
                 int block_shift, CommStats* stats) {
  const int me = d.rank();
  const int bits = 3 * block_shift;
  // 1. Needed blocks that other ranks own (part of): (rank, block key) pairs, deduplicated.
  std::vector<std::pair<int, std::uint32_t>> req;
  std::vector<int> ranks;
  for (std::size_t i = 0; i < owned_keys.size();) {
    const std::uint32_t bk = blockKeyOf(owned_keys[i], block_shift);
    while (i < owned_keys.size() && blockKeyOf(owned_keys[i], block_shift) == bk) ++i;
    for (int t = 0; t < 27; ++t) {
      const std::uint32_t nk =
          neighbourBlockKey(bk, block_shift, t % 3 - 1, (t / 3) % 3 - 1, t / 9 - 1);
      if (nk == 0xFFFFFFFFu) continue;
      d.ranksOverlapping(sortKeyOfKey(std::uint64_t(nk) << bits),
                         sortKeyOfKey(std::uint64_t(nk + 1) << bits), ranks);
      for (int r : ranks)
        if (r != me) req.emplace_back(r, nk);
    }
  }
  std::sort(req.begin(), req.end());
  req.erase(std::unique(req.begin(), req.end()), req.end());
  m_num_requests = req.size();

  // 2. Send the requests; receive the blocks others need from this rank.
  std::vector<std::uint32_t> req_blocks(req.size()), req_index(req.size()), asked;
  std::vector<int> req_rank(req.size());
  for (std::size_t k = 0; k < req.size(); ++k) {
    req_rank[k] = req[k].first;
    req_blocks[k] = req[k].second;
    req_index[k] = std::uint32_t(k);
  }
  CommPlan requests;
  requests.build(d.comm(), req_index, req_rank, stats);
  FieldSet f;
  f.add(req_blocks, asked);
  requests.exchange(f);

  // 3. Export plan: the owned particles of every asked block to the rank that asked.
  std::vector<std::uint32_t> exp_index;
  std::vector<int> exp_rank;
  for (std::size_t k = 0; k < asked.size(); ++k) {
    const std::uint64_t b = std::uint64_t(asked[k]);
    const auto lo = std::lower_bound(owned_keys.begin(), owned_keys.end(), b << bits);
    const auto hi = std::lower_bound(lo, owned_keys.end(), (b + 1) << bits);
    const int q = requests.importRank(k);
    for (auto it = lo; it != hi; ++it) {
      exp_index.push_back(std::uint32_t(it - owned_keys.begin()));
      exp_rank.push_back(q);
    }
  }
  m_plan.build(d.comm(), exp_index, exp_rank, stats);
}

void Halo::importGhosts(const ParticleStore& owned, const std::vector<std::uint32_t>& owned_keys,
                        ParticleStore& ghosts, std::vector<std::uint32_t>& ghost_keys) const {
  ParticleStore g;
  std::vector<std::uint32_t> gk;
  FieldSet f;
  f.add(owned.x, g.x).add(owned.y, g.y).add(owned.z, g.z);
  f.add(owned.vx, g.vx).add(owned.vy, g.vy).add(owned.vz, g.vz);
  f.add(owned.mass, g.mass).add(owned.id, g.id).add(owned.kind, g.kind);
  f.add(owned_keys, gk);
  m_plan.exchange(f);
  // Density and pressure are refreshed after the density passes; start them at zero.
  g.rho.assign(g.x.size(), 0.0f);
  g.p.assign(g.x.size(), 0.0f);
  ghosts = std::move(g);
  ghost_keys = std::move(gk);
}

}  // namespace sph
