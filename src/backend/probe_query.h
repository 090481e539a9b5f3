// What a probe sample asks of the particles (ProbeQuery, built once by ProbeSet in
// src/solver/probes.cpp from the scene's probes) and the raw pieces one sample returns from
// some particles (ProbePartial: one rank's, or every rank's merged). Backend::sampleProbes fills
// a ProbePartial where the particles live; evaluateProbes is the host reference over a particle
// store. Both give the same partial bit for bit (kernels/probes.cuh holds the shared math), so
// probes.csv does not depend on the backend, the particle order or the rank split.
#pragma once

#include <cstdint>
#include <vector>

#include "core/particle_store.h"
#include "probes.cuh"

namespace sph {

struct ProbeQuery {
  ProbeParams params{};
  std::vector<ProbeGroup> groups;  // per [[probe]]: its sample points and their box
  std::vector<ProbePoint> points;
  std::vector<ProbeGauge> gauges;  // per [[gauge]]
};

// One sample's raw pieces from some of the particles.
struct ProbePartial {
  // Per sample point of the point probes (one per probe, several for a sensor disc): (id, W V,
  // W V q...) rows sorted by id; q is p, rho or (vx, vy, vz).
  struct Term {
    uint32_t id;
    double w, q[3];
  };
  std::vector<std::vector<Term>> terms;
  std::vector<double> maxima;  // gauges, then the front, then the max compression (-inf: none)
  // The "fraction" gauges' phi at their levels, one after the other, in 2^-40 fixed point.
  std::vector<long long> fraction;
  // Sum of |rho - rho0| / rho0 over the fluid in 2^-32 fixed point (exact, so in any order)
  // and the number of fluid particles.
  long long dev_sum_fixed = 0, fluid_count = 0;
  // Open scenes: every fluid particle (whatever the density columns), and the run's counters
  // (the same on every rank; set by the recorder).
  long long fluid_all = 0, emitted = 0, removed = 0;
};

// A partial of no particles, sized for q (maxima -inf, sums 0).
ProbePartial emptyPartial(const ProbeQuery& q);

// The host reference: the pieces from the fluid particles of s (kind == kFluid exactly, so ghost
// copies and walls never count), terms sorted by id.
ProbePartial evaluateProbes(const ProbeQuery& q, const ParticleStore& s);

// Appends flat rows (in any order, e.g. as a device kernel wrote them) to out's terms and sorts
// every point's terms by id: the same partial as evaluateProbes gives for the same particles.
void addProbeRows(ProbePartial& out, const ProbeRow* rows, std::size_t n);
void sortProbeTerms(ProbePartial& p);

}  // namespace sph
