// The host reference of a probe sample: see probe_query.h; the per-particle math is
// kernels/probes.cuh, shared with the CUDA kernel.
#include "backend/probe_query.h"

#include <algorithm>
#include <limits>

namespace sph {

ProbePartial emptyPartial(const ProbeQuery& q) {
  ProbePartial out;
  out.terms.resize(q.points.size());
  out.fraction.assign(q.params.n_fraction, 0);
  out.maxima.assign(probeMaxima(q.params), -std::numeric_limits<double>::infinity());
  return out;
}

ProbePartial evaluateProbes(const ProbeQuery& q, const ParticleStore& s) {
  const ProbeParams& P = q.params;
  ProbePartial out = emptyPartial(q);
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kFluid) continue;
    ++out.fluid_all;
    const double x = s.x[i], y = s.y[i], z = s.z[i];
    const double vol = double(s.mass[i]) / double(s.rho[i]);
    for (std::size_t k = 0; k < q.points.size(); ++k) {
      ProbePartial::Term t{s.id[i], 0.0, {0, 0, 0}};
      if (!probeWeight(P, q.points[k], x, y, z, vol, &t.w)) continue;
      probeValues(q.points[k].quantity, t.w, s.p[i], s.rho[i], s.vx[i], s.vy[i], s.vz[i], t.q);
      out.terms[k].push_back(t);
    }
    std::size_t m = 0;
    for (const ProbeGauge& g : q.gauges) {
      const double dx = x - g.x, dy = y - g.y, rh2 = dx * dx + dy * dy;
      if (g.count == 0) {
        if (rh2 <= P.h2) out.maxima[m] = std::max(out.maxima[m], z);
      } else if (rh2 < P.support2) {
        double k_lo, k_hi;
        gaugeLevels(P, g, rh2, z, &k_lo, &k_hi);
        for (double kk = k_lo; kk <= k_hi; kk += 1.0)
          out.fraction[g.first + std::size_t(kk)] += gaugeShare(P, g, rh2, z, vol, kk);
      }
      ++m;
    }
    if (P.front) {
      double f;
      if (frontValue(P, x, y, z, &f)) out.maxima[m] = std::max(out.maxima[m], f);
      ++m;
    }
    if (P.density) {
      const double dev = densityDeviation(P, s.rho[i]);
      out.maxima[m] = std::max(out.maxima[m], dev);
      out.dev_sum_fixed += deviationFixed(dev);
      ++out.fluid_count;
    }
  }
  sortProbeTerms(out);
  return out;
}

void addProbeRows(ProbePartial& out, const ProbeRow* rows, std::size_t n) {
  for (std::size_t r = 0; r < n; ++r)
    out.terms.at(rows[r].point)
        .push_back(
            ProbePartial::Term{rows[r].id, rows[r].w, {rows[r].q[0], rows[r].q[1], rows[r].q[2]}});
  sortProbeTerms(out);
}

void sortProbeTerms(ProbePartial& p) {
  for (auto& terms : p.terms)
    std::sort(terms.begin(), terms.end(),
              [](const ProbePartial::Term& a, const ProbePartial::Term& b) { return a.id < b.id; });
}

}  // namespace sph
