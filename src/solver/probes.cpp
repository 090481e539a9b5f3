// Probes: see probes.h.
#include "solver/probes.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include "core/mpi_check.h"
#include "core/wall_sensor.h"
#include "smoothing.cuh"

namespace sph {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kMaxLevels = 1u << 16;  // levels per "fraction" gauge at most

int valuesOf(const std::string& quantity) { return quantity == "velocity" ? 3 : 1; }

uint32_t quantityOf(const std::string& quantity) {
  if (quantity == "pressure") return kProbePressure;
  if (quantity == "density") return kProbeDensity;
  return kProbeVelocity;
}

std::string formatValue(double v) {
  if (std::isnan(v)) return "nan";
  return fmt::format("{:.9g}", v);
}

}  // namespace

ProbeSet::ProbeSet(const SceneConfig& cfg, const PhysicsParams& phys) : m_cfg(cfg) {
  ProbeParams& P = m_query.params;
  P.kernel = phys.kernel;
  if (phys.kernel == KernelType::kWendlandC2) {
    const WendlandC2 w = WendlandC2::make(phys.h);
    P.h = w.h, P.inv_h = w.inv_h, P.sigma = w.sigma;
  } else {
    const CubicSpline w = CubicSpline::make(phys.h);
    P.h = w.h, P.inv_h = w.inv_h, P.sigma = w.sigma;
  }
  P.support2 = double(phys.support2);
  P.h2 = double(phys.h) * double(phys.h);
  P.rho0 = cfg.rest_density;
  // A particle within 2h of a point lies within this of it along every axis (with room to spare).
  const double reach = 1.01 * std::sqrt(P.support2);
  for (std::size_t k = 0; k < cfg.probes.size(); ++k) {
    const PointProbe& p = cfg.probes[k];
    ProbeGroup g{};
    g.first = uint32_t(m_query.points.size());
    // A sensor disc (validated to lie on a wall face) is sampled every half spacing.
    const int axis = p.diameter > 0 ? wallFaceAxis(cfg, p.position, 0.5 * cfg.spacing) : -1;
    std::vector<Vec3d> at{p.position};
    if (axis >= 0) at = discPoints(p.position, axis, p.diameter, 0.5 * cfg.spacing);
    for (int c = 0; c < 3; ++c) g.lo[c] = at[0][c] - reach, g.hi[c] = at[0][c] + reach;
    for (const Vec3d& q : at) {
      m_query.points.push_back(ProbePoint{q[0], q[1], q[2], quantityOf(p.quantity), uint32_t(k)});
      for (int c = 0; c < 3; ++c)
        g.lo[c] = std::min(g.lo[c], q[c] - reach), g.hi[c] = std::max(g.hi[c], q[c] + reach);
    }
    g.count = uint32_t(m_query.points.size()) - g.first;
    m_query.groups.push_back(g);
    if (p.quantity == "pressure") m_columns.push_back(p.name + "_p [Pa]");
    else if (p.quantity == "density") m_columns.push_back(p.name + "_rho [kg/m^3]");
    else
      for (const char* c : {"_vx [m/s]", "_vy [m/s]", "_vz [m/s]"}) m_columns.push_back(p.name + c);
  }
  for (const auto& g : cfg.gauges) {
    m_columns.push_back(g.name + "_h [m]");
    ProbeGauge lv{g.x, g.y, 0.0, 1.0, 0, 0};
    if (g.method == "fraction") {
      lv.z_lo = std::max(g.z0, cfg.domain.min[2]);
      lv.dz = 0.25 * cfg.spacing;
      const double span = cfg.domain.max[2] - lv.z_lo;
      if (span >= 0) {
        if (span / lv.dz >= double(kMaxLevels - 1)) lv.dz = span / double(kMaxLevels - 1);
        lv.count = uint32_t(std::floor(span / lv.dz)) + 1;
      }
      lv.first = P.n_fraction;
      P.n_fraction += lv.count;
    }
    m_query.gauges.push_back(lv);
  }
  if (cfg.surge_front) {
    m_columns.push_back("front [m]");
    const Vec3d& d = cfg.front_direction;
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    P.front = 1;
    for (int c = 0; c < 3; ++c) P.front_o[c] = cfg.front_origin[c], P.front_dir[c] = d[c] / n;
    P.front_max_height = cfg.front_max_height;
  }
  if (cfg.density_stats) {
    P.density = 1;
    m_columns.push_back("rho_compression_max [1]");
    m_columns.push_back("rho_dev_mean [1]");
  }
  P.n_groups = uint32_t(m_query.groups.size());
  P.n_points = uint32_t(m_query.points.size());
  P.n_gauges = uint32_t(m_query.gauges.size());
  m_counts = cfg.openScene() && !m_columns.empty();
  if (m_counts)
    for (const char* c : {"fluid [1]", "emitted [1]", "removed [1]"}) m_columns.push_back(c);
}

std::vector<double> ProbeSet::finish(ProbePartial all) const {
  sortProbeTerms(all);  // merged from the ranks: each point's terms summed in id order
  std::vector<double> v;
  v.reserve(m_columns.size());
  for (std::size_t k = 0; k < m_cfg.probes.size(); ++k) {
    // The Shepard value at each sample point, then their mean (a sensor disc's points; a point
    // probe has one).
    const std::string& quantity = m_cfg.probes[k].quantity;
    double mean[3] = {0, 0, 0};
    const ProbeGroup& group = m_query.groups[k];
    const std::size_t n_points = group.count;
    for (std::size_t pt = group.first; pt < group.first + group.count; ++pt) {
      const bool first = pt == group.first;
      const auto& terms = all.terms[pt];
      double w = 0, q[3] = {0, 0, 0};
      for (const auto& t : terms) {
        w += t.w;
        for (int c = 0; c < 3; ++c) q[c] += t.q[c];
      }
      for (int c = 0; c < valuesOf(quantity); ++c) {
        const double at = w > 0 ? q[c] / w : (quantity == "pressure" ? 0.0 : kNaN);
        mean[c] = first ? at : mean[c] + at;
      }
    }
    for (int c = 0; c < valuesOf(quantity); ++c)
      v.push_back(n_points == 1 ? mean[c] : mean[c] / double(n_points));
  }
  const double half = 0.5 * m_cfg.spacing;
  std::size_t m = 0;
  for (std::size_t gi = 0; gi < m_cfg.gauges.size(); ++gi) {
    const HeightGauge& g = m_cfg.gauges[gi];
    const double top = all.maxima[m++];
    if (m_query.gauges[gi].count > 0)
      v.push_back(gaugeLevel(gi, all.fraction.data() + m_query.gauges[gi].first));
    else
      v.push_back(std::isfinite(top) ? std::max(0.0, top + half - g.z0) : 0.0);
  }
  if (m_cfg.surge_front) {
    const double f = all.maxima[m++];
    v.push_back(std::isfinite(f) ? f + half : kNaN);
  }
  if (m_cfg.density_stats) {
    const double c = all.maxima[m++];
    v.push_back(std::isfinite(c) ? c : kNaN);
    v.push_back(all.fluid_count > 0
                    ? double(all.dev_sum_fixed) / kDeviationScale / double(all.fluid_count)
                    : kNaN);
  }
  if (m_counts) {
    v.push_back(double(all.fluid_all));
    v.push_back(double(all.emitted));
    v.push_back(double(all.removed));
  }
  return v;
}

double ProbeSet::gaugeLevel(std::size_t g, const long long* phi) const {
  // Going up from the lowest level: the water starts where phi reaches 1/2, and its surface is
  // where phi next falls below 1/2 (linear between the two levels around the crossing).
  const ProbeGauge& lv = m_query.gauges[g];
  const long long half = static_cast<long long>(0.5 * kFractionScale);
  std::size_t k = 0;
  while (k < lv.count && phi[k] < half) ++k;
  if (k == lv.count) return 0.0;  // dry
  while (k + 1 < lv.count && phi[k + 1] >= half) ++k;
  double level = lv.z_lo + double(k) * lv.dz;
  if (k + 1 < lv.count) {
    const double a = double(phi[k]) / kFractionScale, b = double(phi[k + 1]) / kFractionScale;
    level += lv.dz * (a - 0.5) / (a - b);
  }
  return std::max(0.0, level - m_cfg.gauges[g].z0);
}

ProbePartial ProbeSet::reduce(MPI_Comm comm, const ProbePartial& local) const {
  const int rank = mpiRank(comm), size = mpiSize(comm);
  // Terms as rows of 6 doubles: sample point, id, w, q0, q1, q2 (ids < 2^32 are exact).
  std::vector<double> rows;
  for (std::size_t k = 0; k < local.terms.size(); ++k)
    for (const auto& t : local.terms[k])
      rows.insert(rows.end(), {double(k), double(t.id), t.w, t.q[0], t.q[1], t.q[2]});
  int count = static_cast<int>(rows.size());
  std::vector<int> counts(rank == 0 ? size : 0), offsets;
  MPI_CHECK(MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm));
  std::vector<double> all;
  if (rank == 0) {
    offsets.assign(size, 0);
    for (int r = 1; r < size; ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
    all.resize(std::size_t(offsets[size - 1] + counts[size - 1]));
  }
  MPI_CHECK(MPI_Gatherv(rows.data(), count, MPI_DOUBLE, all.data(), counts.data(), offsets.data(),
                        MPI_DOUBLE, 0, comm));
  ProbePartial out;
  out.maxima.assign(local.maxima.size(), 0.0);
  if (!local.maxima.empty())
    MPI_CHECK(MPI_Reduce(local.maxima.data(), out.maxima.data(), int(local.maxima.size()),
                         MPI_DOUBLE, MPI_MAX, 0, comm));
  long long sums[3] = {local.dev_sum_fixed, local.fluid_count, local.fluid_all},
            total[3] = {0, 0, 0};
  MPI_CHECK(MPI_Reduce(sums, total, 3, MPI_LONG_LONG, MPI_SUM, 0, comm));
  out.fraction.assign(local.fraction.size(), 0);
  if (!local.fraction.empty())
    MPI_CHECK(MPI_Reduce(local.fraction.data(), out.fraction.data(), int(local.fraction.size()),
                         MPI_LONG_LONG, MPI_SUM, 0, comm));
  if (rank != 0) return ProbePartial{};
  out.dev_sum_fixed = total[0];
  out.fluid_count = total[1];
  out.fluid_all = total[2];
  out.terms.resize(local.terms.size());
  for (std::size_t r = 0; r + 5 < all.size(); r += 6)
    out.terms[std::size_t(all[r])].push_back(ProbePartial::Term{
        static_cast<uint32_t>(all[r + 1]), all[r + 2], {all[r + 3], all[r + 4], all[r + 5]}});
  return out;
}

// ---- recorder ----------------------------------------------------------------------------------

ProbeRecorder::ProbeRecorder(const SceneConfig& cfg, const PhysicsParams& phys,
                             const std::string& out_dir, bool write, long long resume_after_step)
    : m_set(cfg, phys), m_interval(std::max(1, cfg.probe_interval_steps)) {
  m_t0 = m_last_flush = std::chrono::steady_clock::now();
  if (m_set.empty() || !write) return;
  m_path = out_dir + "/probes.csv";
  if (resume_after_step >= 0) {
    // Keep the comment and header lines and the rows up to the checkpoint's step.
    std::ifstream in(m_path);
    std::string kept, line;
    double wall = 0;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      if (line[0] == '#' || line.rfind("step,", 0) == 0) {
        kept += line + '\n';
        continue;
      }
      char* end = nullptr;
      const long long step = std::strtoll(line.c_str(), &end, 10);
      if (step > resume_after_step) break;
      const auto c2 = line.find(',', line.find(',') + 1);
      if (c2 != std::string::npos) wall = std::strtod(line.c_str() + c2 + 1, nullptr);
      kept += line + '\n';
      m_last_step = step;
    }
    if (!kept.empty()) {
      in.close();
      m_file.open(m_path, std::ios::trunc);
      m_file << kept;
      if (!m_file) throw std::runtime_error(fmt::format("cannot write '{}'", m_path));
      m_probe_seconds = -wall;  // solver_wall continues from the last kept row
      m_started = true;
      return;
    }
  }
  m_file.open(m_path);
  if (!m_file) throw std::runtime_error(fmt::format("cannot write '{}'", m_path));
  m_file << fmt::format("# sph probes of scene '{}': spacing {} m, sampled every {} step(s)\n",
                        cfg.name, cfg.spacing, m_interval);
  m_file << "# solver_wall: wall-clock seconds of stepping since step 0, sampling excluded\n";
  m_file << "step,t [s],solver_wall [s]";
  for (const auto& c : m_set.columns()) m_file << ',' << c;
  m_file << '\n';
}

ProbeRecorder::~ProbeRecorder() {
  if (m_file.is_open()) m_file.flush();
}

void ProbeRecorder::writeRow(long long step, double time, double wall,
                             const std::vector<double>& values) {
  if (!m_file.is_open()) return;
  m_file << step << ',' << formatValue(time) << ',' << fmt::format("{:.6f}", wall);
  for (double v : values) m_file << ',' << formatValue(v);
  m_file << '\n';
  const auto now = std::chrono::steady_clock::now();
  if (now - m_last_flush > std::chrono::seconds(2)) {  // readable while the run goes on
    m_file.flush();
    m_last_flush = now;
  }
}

void ProbeRecorder::sample(long long step, double time, Backend& backend, bool last) {
  if (!due(step, last)) return;
  m_last_step = step;
  const auto t0 = std::chrono::steady_clock::now();
  if (!m_started) m_t0 = t0, m_started = true;  // stepping time starts at the first sample
  const double wall = std::chrono::duration<double>(t0 - m_t0).count() - m_probe_seconds;
  ProbePartial part = m_set.evaluateLocal(backend);
  part.emitted = m_emitted, part.removed = m_removed;
  writeRow(step, time, wall, m_set.finish(std::move(part)));
  m_probe_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void ProbeRecorder::sampleDistributed(MPI_Comm comm, long long step, double time,
                                      Backend& backend, bool last) {
  if (!due(step, last)) return;
  m_last_step = step;
  const auto t0 = std::chrono::steady_clock::now();
  if (!m_started) m_t0 = t0, m_started = true;  // stepping time starts at the first sample
  const double wall = std::chrono::duration<double>(t0 - m_t0).count() - m_probe_seconds;
  ProbePartial all = m_set.reduce(comm, m_set.evaluateLocal(backend));
  all.emitted = m_emitted, all.removed = m_removed;
  if (m_file.is_open()) writeRow(step, time, wall, m_set.finish(std::move(all)));
  m_probe_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void ProbeRecorder::flush() {
  if (m_file.is_open()) m_file.flush();
}

}  // namespace sph
