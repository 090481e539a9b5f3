// Migration (DESIGN.md step 2): after the keys of the owned particles are computed, particles
// whose sort key (key, id) left this rank's range are exported to their owner. The plan (counts,
// offsets, permutation) is built once and every field moves with it; id, kind and mass travel
// with position and velocity, so counts and ids are conserved.
#pragma once

#include <cstdint>
#include <vector>

#include "core/particle_store.h"
#include "dist/comm_plan.h"
#include "dist/decomposition.h"

namespace sph {

class Migration {
 public:
  // Collective. `keys` are the Morton keys of the owned particles of `s`.
  void plan(const Decomposition& d, const ParticleStore& s, const std::vector<std::uint32_t>& keys,
            CommStats* stats = nullptr);
  // Collective. Removes the exports from s and keys and appends the imports (ordered by source
  // rank, then in the sender's order). Every field of ParticleStore moves.
  void apply(ParticleStore& s, std::vector<std::uint32_t>& keys) const;

  std::size_t numExport() const { return m_plan.numExport(); }
  std::size_t numImport() const { return m_plan.numImport(); }
  const CommPlan& commPlan() const { return m_plan; }

 private:
  CommPlan m_plan;
  std::vector<std::uint32_t> m_keep;  // indices that stay, ascending
};

// All 11 fields of a store, for moving with a plan into `dst`.
FieldSet particleFields(const ParticleStore& src, ParticleStore& dst);

// Appends b's particles to a (every field).
void appendParticles(ParticleStore& a, const ParticleStore& b);

}  // namespace sph
