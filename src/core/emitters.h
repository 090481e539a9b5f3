// Emitters ([[emitter]]): the nozzle's lattice of new fluid particles and its timing, shared by
// the scene checks, the scene, the estimate and the solver's emission (src/solver/emission.h).
//
// A nozzle is a circular (radius r) or rectangular (width w x height h) cross-section centred on
// `position`, perpendicular to the unit jet direction d. Its particles sit on the scene's lattice
// spacing dx in that plane, at offsets a e1 + b e2 with a, b = (i - (n - 1) / 2) dx, i < n:
//   rectangle: n_w = floor(w / dx) by n_h = floor(h / dx) points;
//   circle:    the points of the n x n square of side 2r (n = floor(2r / dx)) within r of the axis.
// e1 is horizontal ("across", width) and e2 points up ("height"); for a vertical jet e1 = +x and
// e2 = +y. A new layer of these points leaves the nozzle whenever the emitted column has advanced
// by one spacing: layer k at t_k = start + k dx / U (while t_k < stop, when stop > 0), so layers
// lie dx apart along d and the jet is the lattice moving at U.
// Flow rate: a particle of water at rest occupies one lattice cell dx^3 (the fluid boxes' lattice
// is at rest density by construction: summation density m sum_j W(x_j) = rho0 there), so a layer
// of n points per period dx / U delivers the volume flow rate Q = n dx^2 U; volume_flow_rate
// gives Q and sets U = Q / (n dx^2). Every particle carries the scene's fluid mass
// m = rho0 / sum_j W(x_j), the mass of the fluid boxes' particles, so N particles weigh
// N m = rho0 Q t / (dx^3 sum_j W(x_j)): rho0 Q t within the kernel sum's lattice error, 0.08%
// for the cubic spline at h = 1.2 dx (1.7% for Wendland C2), the same for every fluid particle of
// the scene.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/scene_config.h"

namespace sph {

struct NozzleLattice {
  Vec3d d{0, 0, -1};                          // unit jet direction
  Vec3d e1{1, 0, 0}, e2{0, 1, 0};             // unit vectors across the nozzle (width, height)
  std::vector<std::array<double, 2>> offsets;  // (a, b): point = position + a e1 + b e2 (m)
  double speed = 0;                           // U (m/s)
  double period = 0;                          // dx / U (s) between layers
  double volume_flow_rate = 0;                // Q = n dx^2 U (m^3/s)

  std::size_t perLayer() const { return offsets.size(); }
  Vec3d point(const Emitter& e, std::size_t j) const {
    const auto& o = offsets[j];
    return {e.position[0] + o[0] * e1[0] + o[1] * e2[0], e.position[1] + o[0] * e1[1] + o[1] * e2[1],
            e.position[2] + o[0] * e1[2] + o[1] * e2[2]};
  }
};

// Lattice points a nozzle would have, counted without building them (for the size check).
std::uint64_t nozzlePointBound(const Emitter& e, double spacing);

// The nozzle of e at the lattice spacing (the emitter's keys are assumed valid: see the scene
// checks).
NozzleLattice nozzleLattice(const Emitter& e, double spacing);

// Time of layer k, and whether layer k is emitted at all (before stop).
inline double layerTime(const Emitter& e, const NozzleLattice& L, long long k) {
  return e.start + double(k) * L.period;
}
inline bool layerBeforeStop(const Emitter& e, const NozzleLattice& L, long long k) {
  return e.stop <= 0 || layerTime(e, L, k) < e.stop;
}
// Layers emitted by time t: every k with layerTime <= t (and before stop). The solver's emission
// takes exactly these (it tests the same predicate layer by layer).
long long layersBy(const Emitter& e, const NozzleLattice& L, double t);

// The fastest a particle of this emitter can become: the jet speed plus the fall to the lowest
// point of the domain along gravity, sqrt(U^2 + 2 |g| depth) (sets the default eos.max_speed).
double emitterMaxSpeed(const SceneConfig& cfg, const Emitter& e, const NozzleLattice& L);

}  // namespace sph
