#include "solver/diagnostics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "core/scene.h"

namespace sph {

namespace {

// A fluid particle with fewer other particles than this within 2h belongs to a droplet of a few
// particles (a free-surface particle of a body of water has ~25 at the default h = 1.2 dx).
constexpr int kIsolatedBelow = 12;

bool finite3(float a, float b, float c) { return std::isfinite(a) && std::isfinite(b) && std::isfinite(c); }

// Minimum distance from each fluid particle to any other particle within `support`, through a
// uniform grid of cells `support` wide (particles sorted by cell; 27 cells searched each).
void pairDistances(const ParticleStore& s, const std::vector<uint32_t>& usable, const Vec3d& lo,
                   double support, double* min_dist, std::size_t* isolated) {
  const std::size_t n = usable.size();
  auto cellOf = [&](uint32_t i, int axis) {
    const float v = axis == 0 ? s.x[i] : axis == 1 ? s.y[i] : s.z[i];
    return int64_t(std::floor((double(v) - lo[axis]) / support));
  };
  // 21 bits per axis after an offset: cell indices of any finite float position fit.
  auto key = [](int64_t cx, int64_t cy, int64_t cz) {
    const int64_t o = int64_t(1) << 20;
    auto c = [o](int64_t v) { return uint64_t(std::clamp<int64_t>(v + o, 0, (o << 1) - 1)); };
    return (c(cx) << 42) | (c(cy) << 21) | c(cz);
  };
  std::vector<uint64_t> keys(n);
  std::vector<uint32_t> order(n);
  for (std::size_t k = 0; k < n; ++k) {
    const uint32_t i = usable[k];
    keys[k] = key(cellOf(i, 0), cellOf(i, 1), cellOf(i, 2));
  }
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return keys[a] < keys[b]; });
  std::vector<uint64_t> sorted(n);
  for (std::size_t k = 0; k < n; ++k) sorted[k] = keys[order[k]];
  const double r2max = support * support;
  double best2 = r2max;
  std::size_t lonely = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const uint32_t i = usable[k];
    if (s.kind[i] != kFluid) continue;
    const int64_t cx = cellOf(i, 0), cy = cellOf(i, 1), cz = cellOf(i, 2);
    int neighbours = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const uint64_t kk = key(cx + dx, cy + dy, cz + dz);
          auto it = std::lower_bound(sorted.begin(), sorted.end(), kk);
          for (; it != sorted.end() && *it == kk; ++it) {
            const uint32_t j = usable[order[std::size_t(it - sorted.begin())]];
            if (j == i) continue;
            const double ex = double(s.x[j]) - s.x[i], ey = double(s.y[j]) - s.y[i],
                         ez = double(s.z[j]) - s.z[i];
            const double r2 = ex * ex + ey * ey + ez * ez;
            if (r2 < r2max) {
              ++neighbours;
              best2 = std::min(best2, r2);
            }
          }
        }
    if (neighbours < kIsolatedBelow) ++lonely;
  }
  *min_dist = std::sqrt(best2);
  *isolated = lonely;
}

bool inside(const BoxRegion& b, float x, float y, float z, double tol) {
  return x > b.min[0] + tol && x < b.max[0] - tol && y > b.min[1] + tol && y < b.max[1] - tol &&
         z > b.min[2] + tol && z < b.max[2] - tol;
}

std::string jsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  return fmt::format("{:.9g}", v);
}

std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\', o += c;
    else if (c == '\n') o += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20) o += fmt::format("\\u{:04x}", int(c));
    else o += c;
  }
  return o + "\"";
}

std::string jsonObject(const Diagnostics& d) {
  return fmt::format(
      "{{\"step\": {}, \"time\": {}, \"fluid\": {}, \"boundary\": {}, \"non_finite\": {}, "
      "\"max_density_error\": {}, \"mean_density_error\": {}, \"min_density_ratio\": {}, "
      "\"outside_walls\": {}, "
      "\"outside_domain\": {}, \"min_pair_distance\": {}, \"isolated\": {}, \"max_speed\": {}, "
      "\"kinetic\": {}, "
      "\"potential\": {}, \"energy\": {}{}}}",
      d.step, jsonNumber(d.time), d.fluid, d.boundary, d.non_finite,
      jsonNumber(d.max_density_error), jsonNumber(d.mean_density_error),
      jsonNumber(d.min_density_ratio), d.outside_walls,
      d.outside_domain, jsonNumber(d.min_pair_distance), d.isolated, jsonNumber(d.max_speed),
      jsonNumber(d.kinetic),
      jsonNumber(d.potential), jsonNumber(d.energy()),
      d.emitted >= 0 ? fmt::format(", \"emitted\": {}, \"removed\": {}", d.emitted, d.removed)
                     : std::string());
}

}  // namespace

Diagnostics computeDiagnostics(const ParticleStore& s, const SceneConfig& cfg, double h,
                               long long step, double time) {
  Diagnostics d;
  d.step = step;
  d.time = time;
  const double rho0 = cfg.rest_density, dx = cfg.spacing;
  const double tol = 1e-6 * dx;
  const Vec3d& g = cfg.gravity;
  const Vec3d& lo = cfg.domain.min;
  std::vector<uint32_t> usable;
  usable.reserve(s.size());
  double err_sum = 0;
  std::size_t usable_fluid = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kFluid) {
      ++d.boundary;
      if (finite3(s.x[i], s.y[i], s.z[i])) usable.push_back(uint32_t(i));
      continue;
    }
    ++d.fluid;
    const float x = s.x[i], y = s.y[i], z = s.z[i];
    if (!finite3(x, y, z) || !finite3(s.vx[i], s.vy[i], s.vz[i]) || !std::isfinite(s.rho[i])) {
      ++d.non_finite;
      continue;
    }
    usable.push_back(uint32_t(i));
    const double ratio = double(s.rho[i]) / rho0;
    d.max_density_error = std::max(d.max_density_error, ratio - 1.0);
    d.min_density_ratio = usable_fluid++ == 0 ? ratio : std::min(d.min_density_ratio, ratio);
    err_sum += std::abs(ratio - 1.0);
    const double v2 = double(s.vx[i]) * s.vx[i] + double(s.vy[i]) * s.vy[i] + double(s.vz[i]) * s.vz[i];
    d.kinetic += 0.5 * s.mass[i] * v2;
    d.max_speed = std::max(d.max_speed, std::sqrt(v2));
    d.potential -= s.mass[i] * (g[0] * (x - lo[0]) + g[1] * (y - lo[1]) + g[2] * (z - lo[2]));
    if (x < cfg.domain.min[0] || x > cfg.domain.max[0] || y < cfg.domain.min[1] ||
        y > cfg.domain.max[1] || z < cfg.domain.min[2] || z > cfg.domain.max[2])
      ++d.outside_domain;
    bool behind = false;
    if (cfg.has_container) {
      const BoxRegion& c = cfg.container;
      behind = x < c.min[0] - tol || x > c.max[0] + tol || y < c.min[1] - tol ||
               y > c.max[1] + tol || z < c.min[2] - tol ||
               (!cfg.container_open_top && z > c.max[2] + tol);
    }
    for (const auto& o : cfg.obstacles) behind = behind || inside(o.box, x, y, z, tol);
    d.outside_walls += behind ? 1 : 0;
  }
  const std::size_t finite_fluid = d.fluid - d.non_finite;
  d.mean_density_error = finite_fluid > 0 ? err_sum / double(finite_fluid) : 0.0;
  double min_dist = 0;
  pairDistances(s, usable, lo, 2.0 * h, &min_dist, &d.isolated);
  d.min_pair_distance = min_dist / dx;
  return d;
}

double energyDrift(const Diagnostics& start, const Diagnostics& end) {
  const double e0 = start.energy();
  return e0 != 0 ? (end.energy() - e0) / std::abs(e0) : 0.0;
}

std::string diagnosticsSummary(const Diagnostics& a, const Diagnostics& b) {
  return fmt::format(
      "diagnostics at step {} (t = {:.6g} s), {} fluid particles:\n"
      "  density: max compression rho/rho0 - 1 = {:.4g} (start {:.4g}), mean |rho/rho0 - 1| "
      "{:.4g}, min rho/rho0 {:.4g}\n"
      "  behind a wall: {}, outside the domain: {}, non-finite: {}\n"
      "  min pair distance {:.4g} dx (start {:.4g} dx), isolated particles {}, max speed {:.4g} m/s\n"
      "  energy kinetic {:.6g} J + potential {:.6g} J = {:.6g} J, drift {:+.4g} of the start",
      b.step, b.time, b.fluid, b.max_density_error, a.max_density_error, b.mean_density_error,
      b.min_density_ratio,
      b.outside_walls, b.outside_domain, b.non_finite, b.min_pair_distance, a.min_pair_distance,
      b.isolated, b.max_speed, b.kinetic, b.potential, b.energy(), energyDrift(a, b)) +
         (b.emitted >= 0
              ? fmt::format("\n  open scene: {} particles emitted, {} fluid particles removed "
                            "(domain.outflow) since step 0; the energy counts what came and went",
                            b.emitted, b.removed)
              : std::string());
}

std::string diagnosticsJson(const Diagnostics& start, const Diagnostics& end,
                            const std::string& outcome, const std::string& message,
                            double run_drift) {
  return fmt::format("{{\n  \"outcome\": {},\n  \"message\": {},\n  \"start\": {},\n  \"end\": {},\n"
                     "  \"energy_drift\": {},\n  \"energy_drift_run\": {}\n}}\n",
                     jsonString(outcome), jsonString(message), jsonObject(start), jsonObject(end),
                     jsonNumber(energyDrift(start, end)), jsonNumber(run_drift));
}

void writeDiagnosticsFile(const std::string& path, const Diagnostics& start,
                          const Diagnostics& end, const std::string& outcome,
                          const std::string& message, double run_drift) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << diagnosticsJson(start, end, outcome, message, run_drift);
    if (!f) throw std::runtime_error(fmt::format("cannot write '{}'", tmp));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error(fmt::format("cannot rename '{}' to '{}'", tmp, path));
}

}  // namespace sph
