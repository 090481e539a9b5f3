// Probes (src/solver/probes.h says what they measure): one particle's share of a sample, the
// math that the host reference (evaluateProbes, src/backend/probe_query.cpp) and the CUDA kernel
// (probes.cu) both run, so that the two give the same bits on the same particles. Every sum over
// particles is exact whatever the order: point-probe terms are kept one per (sample point,
// particle) and summed on the host in id order, the gauges' fluid fractions and the deviation
// sum are integers (fixed point), maxima are exact. No contraction: probes.cu is compiled with
// -fmad=false, and the host build emits no FMA. All in double but W, the float kernel of the
// density passes.
#pragma once

#include <math.h>
#include <string.h>

#include <cstdint>

#include "common.cuh"
#include "smoothing.cuh"

namespace sph {

constexpr double kFractionScale = 1099511627776.0;  // 2^40: the gauges' fluid fractions
constexpr double kDeviationScale = 4294967296.0;    // 2^32: the sum of |rho - rho0| / rho0

enum ProbeQuantity : uint32_t { kProbePressure = 0, kProbeDensity = 1, kProbeVelocity = 2 };

// A sample point of the point probes (one per probe, several for a sensor disc).
struct ProbePoint {
  double x, y, z;
  uint32_t quantity;  // ProbeQuantity
  uint32_t probe;     // the [[probe]] it belongs to
};

// A probe's sample points [first, first + count) and the box around them, grown by more than the
// support radius: a particle outside it is beyond 2h of all of them (the CUDA kernel's early
// out; the result is the same with or without it).
struct ProbeGroup {
  double lo[3], hi[3];
  uint32_t first, count;
};

// A [[gauge]] at (x, y). "fraction": count levels z_lo + k dz, k < count, whose phi sums are the
// partial's fraction[first + k]. "highest": count = 0.
struct ProbeGauge {
  double x, y, z_lo, dz;
  uint32_t count, first;
};

// One term of a point probe in flat form (the CUDA kernel's output rows): sample point, particle
// id, W V and W V q (q = p, rho, or v).
struct ProbeRow {
  uint32_t point, id;
  double w, q[3];
};

// What a sample needs besides its points and gauges; built by ProbeSet (src/solver/probes.cpp).
struct ProbeParams {
  KernelType kernel;
  float h, inv_h, sigma;  // the smoothing kernel's fields (CubicSpline / WendlandC2::make(h))
  double support2;        // (2h)^2
  double h2;              // h^2: the "highest" gauges' horizontal reach
  double rho0;            // rest density
  uint32_t n_groups, n_points, n_gauges, n_fraction;
  uint32_t front, density;          // probes.surge_front, probes.density (0 / 1)
  double front_o[3], front_dir[3];  // origin, unit direction
  double front_max_height;          // <= 0: no limit
};

// Maxima, in this order: one per gauge (used by "highest" ones), the front, the max compression.
SPH_HD uint32_t probeMaxima(const ProbeParams& P) { return P.n_gauges + P.front + P.density; }

// std::max / std::min as the host code had them (the first argument on ties and NaN).
SPH_HD double probeMax(double a, double b) { return a < b ? b : a; }
SPH_HD double probeMin(double a, double b) { return b < a ? b : a; }

SPH_HD float probeW(const ProbeParams& P, float r2) {
  if (P.kernel == KernelType::kWendlandC2) return WendlandC2{P.h, P.inv_h, P.sigma}.W(r2);
  return CubicSpline{P.h, P.inv_h, P.sigma}.W(r2);
}

// The Shepard weight W V of a particle at (x, y, z) with volume vol at sample point `at`; false
// beyond the support.
SPH_HD bool probeWeight(const ProbeParams& P, const ProbePoint& at, double x, double y, double z,
                        double vol, double* wv) {
  const double dx = x - at.x, dy = y - at.y, dz = z - at.z;
  const double r2 = dx * dx + dy * dy + dz * dz;
  if (r2 >= P.support2) return false;
  *wv = double(probeW(P, float(r2))) * vol;
  return true;
}

// W V q for the point's quantity.
SPH_HD void probeValues(uint32_t quantity, double wv, float p, float rho, float vx, float vy,
                        float vz, double q[3]) {
  q[0] = q[1] = q[2] = 0.0;
  if (quantity == kProbePressure)
    q[0] = wv * p;
  else if (quantity == kProbeDensity)
    q[0] = wv * rho;
  else
    q[0] = wv * vx, q[1] = wv * vy, q[2] = wv * vz;
}

// A "fraction" gauge's levels [k_lo, k_hi] within reach of a particle at height z and
// horizontal distance^2 rh2 < support2 from its line (empty when k_lo > k_hi).
SPH_HD void gaugeLevels(const ProbeParams& P, const ProbeGauge& g, double rh2, double z,
                        double* k_lo, double* k_hi) {
  const double reach = sqrt(P.support2 - rh2);
  *k_lo = probeMax(0.0, ceil((z - reach - g.z_lo) / g.dz));
  *k_hi = probeMin(double(g.count - 1), floor((z + reach - g.z_lo) / g.dz));
}

// The particle's share of phi = sum V W at level kk, in 2^-40 fixed point (0 beyond the support).
SPH_HD long long gaugeShare(const ProbeParams& P, const ProbeGauge& g, double rh2, double z,
                            double vol, double kk) {
  const double dz = g.z_lo + kk * g.dz - z, r2 = rh2 + dz * dz;
  if (r2 >= P.support2) return 0;
  return llround(double(probeW(P, float(r2))) * vol * kFractionScale);
}

// d.(x - o) of the surge front; false for a particle at or above front_max_height.
SPH_HD bool frontValue(const ProbeParams& P, double x, double y, double z, double* v) {
  if (!(P.front_max_height <= 0 || z - P.front_o[2] < P.front_max_height)) return false;
  *v = P.front_dir[0] * (x - P.front_o[0]) + P.front_dir[1] * (y - P.front_o[1]) +
       P.front_dir[2] * (z - P.front_o[2]);
  return true;
}

SPH_HD double densityDeviation(const ProbeParams& P, float rho) {
  return (double(rho) - P.rho0) / P.rho0;
}
SPH_HD long long deviationFixed(double dev) { return llround(fabs(dev) * kDeviationScale); }

// A maximum as a 64-bit word that orders like the value (atomicMax on the device): 0 stands for
// "none" (-inf) and is below every value; NaN is none (std::max never takes a NaN after -inf);
// -0 is taken as +0 (std::max keeps whichever came first, and the device has no first).
SPH_HD uint64_t orderedBits(double v) {
  if (!(v == v)) return 0;
  if (v == 0.0) v = 0.0;
  uint64_t u;
#if defined(__CUDA_ARCH__)
  u = static_cast<uint64_t>(__double_as_longlong(v));
#else
  memcpy(&u, &v, sizeof u);
#endif
  return (u >> 63) ? ~u : (u | (uint64_t(1) << 63));
}
SPH_HD double fromOrderedBits(uint64_t w) {
  if (w == 0) return -INFINITY;
  const uint64_t u = (w >> 63) ? (w & ~(uint64_t(1) << 63)) : ~w;
  double v;
#if defined(__CUDA_ARCH__)
  v = __longlong_as_double(static_cast<long long>(u));
#else
  memcpy(&v, &u, sizeof v);
#endif
  return v;
}

// The CUDA kernel's output words: the maxima (ordered bits), the fraction sums (two's
// complement), then these four.
SPH_HD uint32_t probeWordSum(const ProbeParams& P) { return probeMaxima(P) + P.n_fraction; }
enum ProbeWordTail : uint32_t {
  kWordDevSum = 0,
  kWordFluidCount,
  kWordFluidAll,
  kWordRows,
  kWordTail
};

}  // namespace sph
