#include "core/emitters.h"

#include <algorithm>
#include <cmath>

namespace sph {

namespace {

Vec3d normalised(const Vec3d& v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return {v[0] / n, v[1] / n, v[2] / n};
}

Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Points of the lattice along one side of the nozzle (as the fluid boxes count theirs).
long long sidePoints(double extent, double dx) {
  return std::max(0LL, (long long)std::floor(extent / dx + 1e-9));
}

}  // namespace

std::uint64_t nozzlePointBound(const Emitter& e, double dx) {
  if (e.radius > 0) {
    const auto n = std::uint64_t(sidePoints(2.0 * e.radius, dx));
    return n * n;
  }
  return std::uint64_t(sidePoints(e.width, dx)) * std::uint64_t(sidePoints(e.height, dx));
}

NozzleLattice nozzleLattice(const Emitter& e, double dx) {
  NozzleLattice L;
  L.d = normalised(e.direction);
  // e2: "up" (+z) without its part along d; a vertical jet takes e1 = +x, e2 = +y.
  const Vec3d up{0, 0, 1};
  const double along = L.d[2];
  const Vec3d u{up[0] - along * L.d[0], up[1] - along * L.d[1], up[2] - along * L.d[2]};
  if (u[0] * u[0] + u[1] * u[1] + u[2] * u[2] < 1e-12) {
    L.e1 = {1, 0, 0};
    L.e2 = {0, 1, 0};
  } else {
    L.e2 = normalised(u);
    L.e1 = normalised(cross(L.e2, L.d));
  }
  const bool circle = e.radius > 0;
  const long long nw = sidePoints(circle ? 2.0 * e.radius : e.width, dx);
  const long long nh = sidePoints(circle ? 2.0 * e.radius : e.height, dx);
  const double r2 = e.radius * e.radius * (1.0 + 1e-12);
  for (long long j = 0; j < nh; ++j)
    for (long long i = 0; i < nw; ++i) {
      const double a = (double(i) - 0.5 * double(nw - 1)) * dx;
      const double b = (double(j) - 0.5 * double(nh - 1)) * dx;
      if (circle && a * a + b * b > r2) continue;
      L.offsets.push_back({a, b});
    }
  const double area = double(L.offsets.size()) * dx * dx;  // the lattice's cross-section
  if (e.speed > 0) L.speed = e.speed;
  else if (area > 0) L.speed = e.volume_flow_rate / area;
  L.period = L.speed > 0 ? dx / L.speed : 0;
  L.volume_flow_rate = area * L.speed;
  return L;
}

long long layersBy(const Emitter& e, const NozzleLattice& L, double t) {
  if (!(L.period > 0) || t < e.start) return 0;
  const double until = e.stop > 0 ? std::min(t, e.stop) : t;
  long long k = (long long)std::floor((until - e.start) / L.period);
  k = std::max(0LL, k - 2);
  // The exact predicate from just below: every layer with layerTime <= t and before stop.
  while (layerTime(e, L, k) <= t && layerBeforeStop(e, L, k)) ++k;
  return k;
}

double emitterMaxSpeed(const SceneConfig& cfg, const Emitter& e, const NozzleLattice& L) {
  const Vec3d& g = cfg.gravity;
  const double gn = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  double depth = 0;
  if (gn > 0)
    for (int c = 0; c < 8; ++c) {
      const Vec3d corner{c & 1 ? cfg.domain.max[0] : cfg.domain.min[0],
                         c & 2 ? cfg.domain.max[1] : cfg.domain.min[1],
                         c & 4 ? cfg.domain.max[2] : cfg.domain.min[2]};
      double along = 0;
      for (int a = 0; a < 3; ++a) along += g[a] / gn * (corner[a] - e.position[a]);
      depth = std::max(depth, along);
    }
  return std::sqrt(L.speed * L.speed + 2.0 * gn * depth);
}

}  // namespace sph
