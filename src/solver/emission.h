// Emission of new fluid particles by the scene's [[emitter]]s (src/core/emitters.h: the nozzle
// lattice and its timing). At the start of every step (before the redistribution) each emitter
// gives the layers due by the current time t: layer k (t_k = start + k dx / U <= t, before stop)
// is one particle per nozzle lattice point j, at
//   x = position + a_j e1 + b_j e2 + U (t - t_k) d
// (the distance the layer has travelled since t_k, a fraction of a spacing), with velocity U d,
// density rho0 and pressure 0 (the equation of state at rest density; the step's density pass
// recomputes both before they are used), the scene's fluid mass, and ids counting up from the
// scene's largest id + 1 (emitters in scene order, layers in time order, points in lattice
// order). Every rank computes the same list from the same state, so the ids are globally unique
// and the run is bitwise the same at every rank count; each rank keeps the records whose
// (key, id) it owns (Domain::redistribute). The state is part of the checkpoint.
#pragma once

#include <cstdint>
#include <vector>

#include "core/scene.h"
#include "dist/domain.h"

namespace sph {

struct EmitterState {
  std::vector<long long> layers;  // layers emitted so far, per emitter (cfg.emitters order)
  std::uint64_t next_id = 0;      // id of the next new particle
  std::uint64_t emitted = 0;      // particles emitted so far, all emitters
};

// The state of a run that has emitted nothing yet: next_id = the scene's particle count (its
// ids are 0..n-1).
EmitterState initialEmitterState(const Scene& scene);

// Appends the records (and sort keys) of every layer due by time t to out and advances the
// state. Throws SimulationError when the ids would pass 2^32 - 2.
void emitLayers(const Scene& scene, const MortonTables& tables, double t, long long step,
                EmitterState& state, Domain::Arrivals& out);

}  // namespace sph
