// Error measures of `sph validate`; see validate_checks.h.
#include "app/validate_checks.h"

#include <fmt/format.h>

#include "core/emitters.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sph::app {

namespace {

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    out.push_back(cell);
  }
  return out;
}

// The column of `name` or a clear error naming the run's file.
int need(const CsvTable& t, const std::string& name, const std::string& what) {
  const int c = t.column(name);
  if (c < 0)
    throw std::runtime_error(fmt::format("probes.csv has no column '{}' ({})", name, what));
  return c;
}

double gravity(const SceneConfig& s) {
  return std::sqrt(s.gravity[0] * s.gravity[0] + s.gravity[1] * s.gravity[1] +
                   s.gravity[2] * s.gravity[2]);
}

// Largest compression over the run, in %, when the scene writes it.
void addDensity(const CheckSpec& spec, const CsvTable& probes, CheckResult& r) {
  const int c = probes.column("rho_compression_max");
  if (c < 0) return;
  double mx = kNaN;
  for (std::size_t i = 0; i < probes.rows.size(); ++i) {
    const double v = probes.number(i, c);
    if (std::isfinite(v)) mx = std::isnan(mx) ? v : std::max(mx, v);
  }
  r.metrics.push_back(Metric{"density_max", "max density deviation (rho - rho0) / rho0",
                             100 * mx, "%", spec.density_target});
}

CheckResult surgeFront(const CheckSpec& spec, const SceneConfig& scene, const CsvTable& probes,
                       const CsvTable& ref) {
  const double a = scene.fluids.at(0).box.max[0] - scene.fluids.at(0).box.min[0];
  const double scale = std::sqrt(2 * gravity(scene) / a);
  const int ct = need(probes, "t", "time"), cf = need(probes, "front", "probes.surge_front");
  CheckResult r;
  std::vector<double> T, Z;
  for (std::size_t i = 0; i < probes.rows.size(); ++i) {
    const double t = probes.number(i, ct), f = probes.number(i, cf);
    if (!std::isfinite(t) || !std::isfinite(f)) continue;
    T.push_back(t * scale);
    Z.push_back(f / a);
    r.curve.push_back({t * scale, f / a});
  }
  r.curve_header = "T,Z";
  const int rs = ref.column("series"), rT = ref.column("T"), rZ = ref.column("Z");
  if (rT < 0 || rZ < 0) throw std::runtime_error("reference data has no T and Z columns");
  double sum2 = 0, worst = 0;
  int n = 0, missing = 0;
  std::vector<std::pair<double, double>> pts;  // the reference points compared (T, Z)
  for (std::size_t i = 0; i < ref.rows.size(); ++i) {
    if (!spec.series.empty() && rs >= 0 && ref.rows[i][std::size_t(rs)] != spec.series) continue;
    const double Tr = ref.number(i, rT), Zr = ref.number(i, rZ);
    if (!(Tr <= spec.t_max) || !(Zr > 0) || Tr <= 0) continue;
    const double z = interpolate(T, Z, Tr);
    if (std::isnan(z)) {
      ++missing;
      continue;
    }
    const double e = (z - Zr) / Zr;
    sum2 += e * e;
    worst = std::max(worst, std::fabs(e));
    ++n;
    pts.emplace_back(Tr, Zr);
  }
  // Diagnostic, not a target: the release delay dT >= 0 (the simulated front compared at T - dT)
  // that fits the data best, and the RMS error left with it. A lead that a delay explains is
  // one of the start (the experiment's gate or diaphragm), not of the flow that follows.
  double best_shift = kNaN, best_rms = kNaN;
  if (!pts.empty() && missing == 0)
    for (int k = 0; k <= 100; ++k) {
      const double dT = 0.01 * k;
      double s2 = 0;
      int m = 0;
      for (const auto& [Tr, Zr] : pts) {
        const double z = Tr - dT <= 0 ? 1.0 : interpolate(T, Z, Tr - dT);
        if (std::isnan(z)) continue;
        s2 += ((z - Zr) / Zr) * ((z - Zr) / Zr);
        ++m;
      }
      if (m == int(pts.size()) && (std::isnan(best_rms) || std::sqrt(s2 / m) < best_rms))
        best_rms = std::sqrt(s2 / m), best_shift = dT;
    }
  const bool ok = n > 0 && missing == 0;
  if (missing) r.note = fmt::format("{} reference point(s) with T <= {} lie beyond the run", missing, spec.t_max);
  r.metrics.push_back(Metric{"front_rms", fmt::format("surge front RMS error, T <= {}", spec.t_max),
                             ok ? 100 * std::sqrt(sum2 / n) : kNaN, "%", spec.target});
  r.metrics.push_back(Metric{"front_max", fmt::format("surge front max error, T <= {}", spec.t_max),
                             ok ? 100 * worst : kNaN, "%", kNaN});
  r.metrics.push_back(Metric{"front_points", "reference points compared", double(n), "1", kNaN});
  r.metrics.push_back(Metric{"front_delay", "release delay dT fitting best (diagnostic)",
                             best_shift, "1", kNaN});
  r.metrics.push_back(Metric{"front_rms_delayed", "surge front RMS error with that delay",
                             100 * best_rms, "%", kNaN});
  addDensity(spec, probes, r);
  return r;
}

CheckResult hydrostatic(const CheckSpec& spec, const SceneConfig& scene, const CsvTable& probes) {
  double H = -1e300;
  for (const auto& f : scene.fluids) H = std::max(H, f.box.max[2]);
  const double rho_g = scene.rest_density * gravity(scene);
  const int ct = need(probes, "t", "time");
  double t_end = 0;
  for (std::size_t i = 0; i < probes.rows.size(); ++i) t_end = std::max(t_end, probes.number(i, ct));
  const double t_from = spec.average_from * t_end;
  CheckResult r;
  r.curve_header = "z [m],p_mean [Pa],p_exact [Pa]";
  double num = 0, den = 0;
  int used = 0;
  for (const auto& pr : scene.probes) {
    if (pr.quantity != "pressure") continue;
    const int c = need(probes, pr.name + "_p", "pressure probe");
    double s = 0;
    int n = 0;
    for (std::size_t i = 0; i < probes.rows.size(); ++i) {
      if (probes.number(i, ct) < t_from) continue;
      const double v = probes.number(i, c);
      if (std::isfinite(v)) s += v, ++n;
    }
    const double z = pr.position[2];
    const double exact = rho_g * (H - z);
    const double mean = n ? s / n : kNaN;
    r.curve.push_back({z, mean, exact});
    num += (mean - exact) * (mean - exact);
    den += exact * exact;
    ++used;
  }
  if (used == 0) throw std::runtime_error("the scene has no pressure probes");
  std::sort(r.curve.begin(), r.curve.end());
  r.metrics.push_back(Metric{"pressure_l2",
                             fmt::format("hydrostatic pressure L2 error ({} probes, t >= {:.3g} s)",
                                         used, t_from),
                             den > 0 ? 100 * std::sqrt(num / den) : kNaN, "%", spec.target});
  addDensity(spec, probes, r);
  return r;
}

CheckResult wallPressure(const CheckSpec& spec, const SceneConfig& scene, const CsvTable& probes,
                         const CsvTable& ref) {
  double zmin = 1e300, zmax = -1e300;
  for (const auto& f : scene.fluids) zmin = std::min(zmin, f.box.min[2]), zmax = std::max(zmax, f.box.max[2]);
  const double H = zmax - zmin, g = gravity(scene);
  const double tscale = std::sqrt(g / H), pscale = 1.0 / (scene.rest_density * g * H);
  const int ct = need(probes, "t", "time");
  CheckResult r;
  // Curve: T and P of every pressure probe (sensor columns in scene order).
  r.curve_header = "T";
  std::vector<int> cols;
  for (const auto& pr : scene.probes)
    if (pr.quantity == "pressure") {
      cols.push_back(need(probes, pr.name + "_p", "pressure probe"));
      r.curve_header += "," + pr.name;
    }
  const int cs = need(probes, spec.sensor + "_p", "the sensor named by the case");
  std::vector<double> T, P;
  for (std::size_t i = 0; i < probes.rows.size(); ++i) {
    const double t = probes.number(i, ct);
    std::vector<double> row{t * tscale};
    for (int c : cols) row.push_back(probes.number(i, c) * pscale);
    r.curve.push_back(row);
    T.push_back(t * tscale);
    P.push_back(probes.number(i, cs) * pscale);
  }
  // Reference: first-impact window T in [2, 3.5] of the percentile curves.
  const int rT = ref.column("t_sqrt_g_over_H"), rlo = ref.column("p_over_rhogH_p2_5"),
            rmed = ref.column("p_over_rhogH_median"), rhi = ref.column("p_over_rhogH_p97_5");
  if (rT < 0 || rlo < 0 || rmed < 0 || rhi < 0)
    throw std::runtime_error("reference data lacks the percentile columns");
  double med_peak = -1e300, lo_peak = -1e300, hi_peak = -1e300, med_impact = kNaN;
  for (std::size_t i = 0; i < ref.rows.size(); ++i) {
    const double t = ref.number(i, rT);
    if (std::isnan(med_impact) && ref.number(i, rmed) > 0.1) med_impact = t;
    if (t < 2.0 || t > 3.5) continue;
    med_peak = std::max(med_peak, ref.number(i, rmed));
    lo_peak = std::max(lo_peak, ref.number(i, rlo));
    hi_peak = std::max(hi_peak, ref.number(i, rhi));
  }
  // The percentiles are taken over ~100 repeats at each instant, so their median is smooth: the
  // pressure spikes of single impacts (in the experiment as in a weakly compressible run) fall
  // at different instants and do not survive it. The run is therefore compared through a
  // centred moving average of width spec.filter_T (the raw peak is reported beside it).
  std::vector<double> Pf(P.size(), kNaN);
  {
    std::size_t lo = 0, hi = 0;
    double sum = 0;
    int cnt = 0;
    for (std::size_t i = 0; i < T.size(); ++i) {
      while (hi < T.size() && T[hi] <= T[i] + 0.5 * spec.filter_T) {
        if (std::isfinite(P[hi])) sum += P[hi], ++cnt;
        ++hi;
      }
      while (lo < hi && T[lo] < T[i] - 0.5 * spec.filter_T) {
        if (std::isfinite(P[lo])) sum -= P[lo], --cnt;
        ++lo;
      }
      if (cnt > 0 && std::isfinite(P[i])) Pf[i] = sum / cnt;
    }
  }
  double peak = kNaN, raw_peak = kNaN, impact = kNaN;
  bool reached = false;
  for (std::size_t i = 0; i < T.size(); ++i) {
    if (!std::isfinite(P[i])) continue;
    if (T[i] >= 3.5) reached = true;
    if (std::isnan(impact) && P[i] > 0.1) impact = T[i];
    if (T[i] >= 2.0 && T[i] <= 3.5) {
      raw_peak = std::isnan(raw_peak) ? P[i] : std::max(raw_peak, P[i]);
      if (std::isfinite(Pf[i])) peak = std::isnan(peak) ? Pf[i] : std::max(peak, Pf[i]);
    }
  }
  if (!reached) {
    r.note = "the run ended before T = 3.5 (end of the first-impact window)";
    peak = raw_peak = kNaN;
  }
  r.metrics.push_back(Metric{"peak_error",
                             fmt::format("first-impact peak, moving average over T +- {:g}, "
                                         "|P - median| / median",
                                         0.5 * spec.filter_T),
                             100 * std::fabs(peak - med_peak) / med_peak, "%", spec.target});
  r.metrics.push_back(Metric{"peak", fmt::format("that peak P (median {:.3g}, band {:.3g}-{:.3g})",
                                                 med_peak, lo_peak, hi_peak),
                             peak, "1", kNaN});
  r.metrics.push_back(Metric{"peak_in_band", "that peak inside the 2.5-97.5 % band (1 = yes)",
                             std::isnan(peak) ? kNaN : double(peak >= lo_peak && peak <= hi_peak),
                             "1", kNaN});
  r.metrics.push_back(Metric{"peak_raw", "unfiltered peak P (single samples)", raw_peak, "1", kNaN});
  r.metrics.push_back(Metric{"impact_T", fmt::format("impact T (P > 0.1; median {:.3g})", med_impact),
                             impact, "1", kNaN});
  addDensity(spec, probes, r);
  return r;
}

// Issue 16: the mean water level of a closed basin filled by a jet against the volume that has
// arrived. The volume comes from the run's own counts: a particle of water at rest takes one
// lattice cell dx^3 (core/emitters.h; the gauges read a resting lattice pool of N particles at
// N dx^3 / A within a quarter spacing), so V_out = emitted dx^3 is exactly what the nozzle has
// put into the run by the sample, without the up-to-one-layer rounding of Q t (n dx^3 / A,
// 0.3 mm in the 0.5 m basin at 1 cm), and lost splashes are removed dx^3. (N m / rho0 would
// carry the kernel sum's lattice error instead: 0.08% for the cubic spline, 1.7% Wendland C2.)
// Still in the air is what left the nozzle within the last fall time to the surface,
// V_air = Q |[t - t_fall(h), t] and [start, stop]|, solved with h by fixed-point iteration.
CheckResult basinLevel(const CheckSpec& spec, const SceneConfig& scene, const CsvTable& probes) {
  const std::string why = basinSceneProblem(scene);
  if (!why.empty()) throw std::runtime_error("basin_level: " + why);
  const Emitter& e = scene.emitters.front();
  const double dx = scene.spacing, cell = dx * dx * dx, g = gravity(scene);
  const NozzleLattice L = nozzleLattice(e, dx);
  const double Q = L.volume_flow_rate;
  // The vertical speed at the exit (down positive): the fall is ballistic from there.
  const double U_down = L.speed * (-L.d[2]);
  const double A = (scene.container.max[0] - scene.container.min[0]) *
                   (scene.container.max[1] - scene.container.min[1]);
  const double z_floor = scene.container.min[2], z_n = e.position[2];
  const double t_land = e.start + fallTime(U_down, z_n - z_floor, g);
  const double t_stop = e.stop > 0 ? e.stop : 1e300;
  const int ct = need(probes, "t", "time");
  std::vector<int> cg;
  for (const auto& gauge : scene.gauges) cg.push_back(need(probes, gauge.name + "_h", "gauge"));
  const int ce = probes.column("emitted"), cr = probes.column("removed");
  // Volume that has left the nozzle by t when the run's count is not in the file: Q (t - start),
  // up to stop.
  auto flowed = [&](double t) { return Q * std::max(0.0, std::min(t, t_stop) - e.start); };
  auto model = [&](double v_net, double t) {
    double h = std::max(0.0, v_net / A);
    for (int it = 0; it < 100; ++it) {
      const double tf = fallTime(U_down, std::max(0.0, z_n - z_floor - h), g);
      const double air = Q * std::max(0.0, std::min(t, t_stop) - std::max(t - tf, e.start));
      const double next = std::max(0.0, (v_net - air) / A);
      if (std::fabs(next - h) < 1e-12) return next;
      h = next;
    }
    return h;
  };
  // Final level of the full fill (no removals): for the default settling time.
  const double v_all = e.stop > 0 ? double(L.perLayer()) * double(layersBy(e, L, e.stop)) * cell : 0;
  const double t_fall_end = fallTime(U_down, std::max(0.0, z_n - z_floor - v_all / A), g);
  const double margin = std::isnan(spec.land_margin) ? 2 * (t_land - e.start) : spec.land_margin;
  const double settle = std::isnan(spec.settle) ? t_fall_end + 0.2 : spec.settle;
  const double fill_from = t_land + margin, settled_from = t_stop + settle;
  const double min_h = spec.min_depth * dx;

  CheckResult r;
  r.curve_header = "t [s],h_model [m],h_gauges [m],error [%],phase";
  double fill_max = 0, fill_sum = 0, set_max = 0, set_sum = 0, removed = 0;
  int n_fill = 0, n_set = 0;
  bool counts = ce >= 0;
  for (std::size_t i = 0; i < probes.rows.size(); ++i) {
    const double t = probes.number(i, ct);
    if (!std::isfinite(t)) continue;
    double hg = 0;
    bool ok = true;
    for (int c : cg) {
      const double v = probes.number(i, c);
      ok = ok && std::isfinite(v);
      hg += v / double(cg.size());
    }
    const double em = ce >= 0 ? probes.number(i, ce) : kNaN;
    const double rm = cr >= 0 ? probes.number(i, cr) : 0.0;
    if (!ok || (ce >= 0 && !std::isfinite(em))) continue;
    if (std::isfinite(rm)) removed = rm;
    const double v_out = ce >= 0 ? em * cell : flowed(t);
    const double h = model(v_out - (std::isfinite(rm) ? rm : 0.0) * cell, t);
    const double err = h > 0 ? (hg - h) / h : kNaN;
    // phase: 1 compared while filling, 2 compared after the jet, 0 not compared
    int phase = 0;
    if (t < t_stop && t >= fill_from && h >= min_h && std::isfinite(err)) phase = 1;
    if (t >= settled_from && h >= min_h && std::isfinite(err)) phase = 2;
    if (phase == 1) fill_max = std::max(fill_max, std::fabs(err)), fill_sum += err, ++n_fill;
    if (phase == 2) set_max = std::max(set_max, std::fabs(err)), set_sum += err, ++n_set;
    r.curve.push_back({t, h, hg, 100 * err, double(phase)});
  }
  std::vector<std::string> notes;
  if (!counts) notes.push_back("probes.csv has no emitted count: V_out = Q (t - start) instead");
  if (n_fill == 0)
    notes.push_back(fmt::format("no sample while filling (t >= {:.3g} s, before {:.3g} s, level >= "
                                "{:g} m)",
                                fill_from, t_stop, min_h));
  if (n_set == 0 && e.stop > 0)
    notes.push_back(fmt::format("no sample after the jet (t >= {:.3g} s): the run ended before", settled_from));
  for (const auto& n : notes) r.note += (r.note.empty() ? "" : "; ") + n;
  const std::string fill_what = fmt::format("{:.3g} <= t < {:.3g} s", fill_from, t_stop);
  const std::string set_what = fmt::format("t >= {:.3g} s", settled_from);
  r.metrics.push_back(Metric{"level_fill_max",
                             fmt::format("level max abs(h - h_model) / h_model filling, {}", fill_what),
                             n_fill ? 100 * fill_max : kNaN, "%", spec.target});
  r.metrics.push_back(Metric{"level_fill_mean", "level mean (h - h_model) / h_model filling",
                             n_fill ? 100 * fill_sum / n_fill : kNaN, "%", kNaN});
  r.metrics.push_back(Metric{"level_settled_max",
                             fmt::format("level max abs(h - h_model) / h_model after the jet, {}", set_what),
                             n_set ? 100 * set_max : kNaN, "%", spec.target});
  r.metrics.push_back(Metric{"level_settled_mean", "level mean (h - h_model) / h_model after the jet",
                             n_set ? 100 * set_sum / n_set : kNaN, "%", kNaN});
  r.metrics.push_back(Metric{"level_samples", "samples compared (filling + after)",
                             double(n_fill + n_set), "1", kNaN});
  r.metrics.push_back(Metric{"t_land", "first layer on the floor t_land", t_land, "s", kNaN});
  r.metrics.push_back(Metric{"removed", "fluid particles removed (outflow)", removed, "1", kNaN});
  addDensity(spec, probes, r);
  return r;
}

}  // namespace

double fallTime(double U, double H, double g) {
  return g > 0 ? (std::sqrt(U * U + 2 * g * std::max(0.0, H)) - U) / g : kNaN;
}

std::string basinSceneProblem(const SceneConfig& s) {
  if (s.emitters.size() != 1)
    return fmt::format("the scene must have exactly one [[emitter]] (it has {})", s.emitters.size());
  if (!s.has_container) return "the scene has no [container] (its inner area is the basin's)";
  if (s.gauges.empty()) return "the scene has no [[gauge]] (the level is their mean)";
  if (s.gravity[0] != 0 || s.gravity[1] != 0 || !(s.gravity[2] < 0))
    return "gravity must point along -z (the gauges measure heights in z)";
  const Emitter& e = s.emitters.front();
  if (e.position[2] <= s.container.min[2]) return "the nozzle is not above the container's floor";
  return "";
}

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name || header[i].rfind(name + " [", 0) == 0) return int(i);
  return -1;
}

double CsvTable::number(std::size_t row, int col) const {
  if (col < 0 || row >= rows.size() || std::size_t(col) >= rows[row].size()) return kNaN;
  const std::string& s = rows[row][std::size_t(col)];
  if (s.empty()) return kNaN;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  return end == s.c_str() ? kNaN : v;
}

CsvTable readCsv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(fmt::format("cannot read '{}'", path));
  CsvTable t;
  std::string line;
  bool header = true;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    if (header) {
      t.header = splitCsv(line);
      header = false;
    } else {
      t.rows.push_back(splitCsv(line));
    }
  }
  if (header) throw std::runtime_error(fmt::format("'{}' has no header line", path));
  return t;
}

double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (x.empty() || at < x.front() || at > x.back()) return kNaN;
  const auto it = std::lower_bound(x.begin(), x.end(), at);
  const std::size_t k = std::size_t(it - x.begin());
  if (k == 0) return y[0];
  const double x0 = x[k - 1], x1 = x[k];
  return x1 > x0 ? y[k - 1] + (y[k] - y[k - 1]) * (at - x0) / (x1 - x0) : y[k];
}

CheckResult runCheck(const CheckSpec& spec, const SceneConfig& scene, const CsvTable& probes,
                     const CsvTable& reference) {
  if (spec.check == "surge_front") return surgeFront(spec, scene, probes, reference);
  if (spec.check == "hydrostatic") return hydrostatic(spec, scene, probes);
  if (spec.check == "wall_pressure") return wallPressure(spec, scene, probes, reference);
  if (spec.check == "basin_level") return basinLevel(spec, scene, probes);
  throw std::runtime_error(fmt::format("unknown check '{}'", spec.check));
}

}  // namespace sph::app
