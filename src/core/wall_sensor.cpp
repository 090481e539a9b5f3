#include "core/wall_sensor.h"

#include <cmath>

namespace sph {

namespace {

// Distance of p from the face of box [lo, hi] normal to `axis` at coordinate `at`, or -1 when p
// is off the face's extent in the other axes (padded by tol) or farther than tol from its plane.
double faceDistance(const Vec3d& lo, const Vec3d& hi, int axis, double at, const Vec3d& p,
                    double tol) {
  for (int a = 0; a < 3; ++a)
    if (a != axis && (p[a] < lo[a] - tol || p[a] > hi[a] + tol)) return -1.0;
  const double d = std::fabs(p[axis] - at);
  return d <= tol ? d : -1.0;
}

}  // namespace

int wallFaceAxis(const SceneConfig& c, const Vec3d& p, double tol) {
  int best = -1;
  double best_d = INFINITY;
  auto consider = [&](const BoxRegion& b, bool top) {
    for (int a = 0; a < 3; ++a)
      for (int side = 0; side < 2; ++side) {
        if (a == 2 && side == 1 && !top) continue;
        const double d = faceDistance(b.min, b.max, a, side ? b.max[a] : b.min[a], p, tol);
        if (d >= 0 && d < best_d) best_d = d, best = a;
      }
  };
  if (c.has_container) consider(c.container, !c.container_open_top);
  for (const auto& o : c.obstacles) consider(o.box, true);
  return best;
}

std::vector<Vec3d> discPoints(const Vec3d& centre, int axis, double diameter, double step) {
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  const double radius = 0.5 * diameter;
  const int n = step > 0 ? int(std::floor(radius / step)) : 0;
  std::vector<Vec3d> out;
  for (int j = -n; j <= n; ++j)
    for (int i = -n; i <= n; ++i) {
      const double du = i * step, dv = j * step;
      if (du * du + dv * dv > radius * radius * (1 + 1e-12)) continue;
      Vec3d q = centre;
      q[u] += du;
      q[v] += dv;
      out.push_back(q);
    }
  if (out.empty()) out.push_back(centre);
  return out;
}

}  // namespace sph
