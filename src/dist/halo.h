// Halo (DESIGN.md steps 5 and 7): each rank imports as ghosts the particles of every block
// (2^block_shift cells, one support radius wide) that lies in the 27-neighbourhood of one of its
// occupied blocks and that another rank owns, wholly or in part (a block may straddle key
// ranges). Built in two exchanges per sort: block requests to the ranks whose key range meets
// a needed block, then the owners' particles of those blocks. The resulting plan is reused for
// every later refresh (densities and pressures after each density pass).
#pragma once

#include <cstdint>
#include <vector>

#include "core/particle_store.h"
#include "dist/comm_plan.h"
#include "dist/decomposition.h"

namespace sph {

class Halo {
 public:
  // Collective. `owned_keys` are the Morton keys of this rank's owned particles, ascending.
  void build(const Decomposition& d, const std::vector<std::uint32_t>& owned_keys, int block_shift,
             CommStats* stats = nullptr);
  // Collective. Imports every field of the ghosts (kind as the owner has it, no ghost flag) and
  // their keys; ghosts are ordered by source rank, then by (key, id).
  void importGhosts(const ParticleStore& owned, const std::vector<std::uint32_t>& owned_keys,
                    ParticleStore& ghosts, std::vector<std::uint32_t>& ghost_keys) const;

  // Exports index the owned store; import k is ghost k.
  const CommPlan& plan() const { return m_plan; }
  std::size_t numGhosts() const { return m_plan.numImport(); }
  // Blocks this rank asked other ranks for (for tests and diagnostics).
  std::size_t numRequestedBlocks() const { return m_num_requests; }

 private:
  CommPlan m_plan;
  std::size_t m_num_requests = 0;
};

}  // namespace sph
