#include "core/scene.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "density_rate.cuh"

namespace sph {

KernelType kernelFromName(const std::string& name) {
  if (name == "wendland_c2") return KernelType::kWendlandC2;
  return KernelType::kCubicSpline;
}

GridParams makeGrid(const Vec3d& lo, const Vec3d& hi, double support) {
  const double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  // Largest k with support / 2^k >= extent / 1024: blocks of 2^k cells are exactly R wide.
  int k = int(std::floor(std::log2(double(kGridCells) * support / extent)));
  k = std::clamp(k, 0, kGridBits);
  GridParams g{};
  g.origin = Vec3{float(lo[0]), float(lo[1]), float(lo[2])};
  // Very small support: one-cell blocks, the cell set by the domain (blocks then exceed R).
  g.cell = float(std::max(support / double(1u << k), extent / double(kGridCells)));
  while (double(g.cell) * double(kGridCells) < extent) g.cell = std::nextafter(g.cell, 1e30f);
  // Guard against rounding making the block narrower than the support radius.
  while (double(g.cell) * double(1u << k) < support) g.cell = std::nextafter(g.cell, 1e30f);
  g.inv_cell = 1.0f / g.cell;
  g.block_shift = k;
  return g;
}

double latticeKernelSum(KernelType kernel, double h, double dx) {
  const int n = int(std::ceil(2.0 * h / dx)) + 1;
  double sum = 0;
  const auto cs = CubicSpline::make(float(h));
  const auto wc = WendlandC2::make(float(h));
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k) {
        const float r2 = float((i * i + j * j + k * k) * dx * dx);
        sum += kernel == KernelType::kWendlandC2 ? wc.W(r2) : cs.W(r2);
      }
  return sum;
}

// W(r) of the scene's kernel (the anti-clumping weight's reference W(dx), shifting.cuh).
double kernelValue(KernelType kernel, double h, double r) {
  const float r2 = float(r * r);
  return kernel == KernelType::kWendlandC2 ? WendlandC2::make(float(h)).W(r2)
                                           : CubicSpline::make(float(h)).W(r2);
}

long long latticeCount(double lo, double hi, double dx) {
  return std::max(0LL, (long long)std::floor((hi - lo) / dx + 1e-9));
}

namespace {

bool inside(const BoxRegion& b, double x, double y, double z, double pad = 0) {
  return x > b.min[0] - pad && x < b.max[0] + pad && y > b.min[1] - pad && y < b.max[1] + pad &&
         z > b.min[2] - pad && z < b.max[2] + pad;
}

void checkInDomain(const SceneConfig& c, const ParticleStore& s, std::size_t from,
                   const std::string& what) {
  for (std::size_t i = from; i < s.size(); ++i) {
    const double p[3] = {s.x[i], s.y[i], s.z[i]};
    for (int a = 0; a < 3; ++a)
      if (p[a] < c.domain.min[a] || p[a] > c.domain.max[a])
        throw ConfigError(fmt::format(
            "{}: {} reach outside the domain (particle at [{:.4g}, {:.4g}, {:.4g}] m, domain "
            "[{}, {}, {}]..[{}, {}, {}] m); enlarge domain.min/domain.max",
            c.name, what, p[0], p[1], p[2], c.domain.min[0], c.domain.min[1], c.domain.min[2],
            c.domain.max[0], c.domain.max[1], c.domain.max[2]));
  }
}

DensityRate densityRateOf(const SceneConfig& c) {
  if (c.density != "continuity") return DensityRate::kSummation;
  if (c.density_diffusion == "molteni") return DensityRate::kMolteni;
  if (c.density_diffusion == "fourtakas") return DensityRate::kFourtakas;
  return DensityRate::kContinuity;
}

// The starting density of the continuity equation: hydrostatic, rho = eos.density(rho0 |g| d),
// d the depth of the particle below the top of the water in its lattice column (columns of one
// spacing across gravity; the top is the highest fluid particle's height plus dx/2), so that
// water at rest starts at rest instead of ringing from a uniform rho0. (A summation density needs
// none: it is computed from the positions before the first step.)
void setHydrostaticDensity(ParticleStore& s, std::size_t n_fluid, const PhysicsParams& P,
                           double dx) {
  const double gx = P.gravity.x, gy = P.gravity.y, gz = P.gravity.z;
  const double g = std::sqrt(gx * gx + gy * gy + gz * gz);
  const double rho0 = P.eos.rho0;
  if (!(g > 0)) {
    for (std::size_t i = 0; i < n_fluid; ++i) s.rho[i] = float(rho0);
    return;
  }
  const double up[3] = {-gx / g, -gy / g, -gz / g};
  // Two unit vectors across gravity: up x e, e the axis least aligned with up, then up x e1.
  int a = 0;
  for (int k = 1; k < 3; ++k)
    if (std::fabs(up[k]) < std::fabs(up[a])) a = k;
  double e[3] = {0, 0, 0};
  e[a] = 1;
  double e1[3] = {up[1] * e[2] - up[2] * e[1], up[2] * e[0] - up[0] * e[2],
                  up[0] * e[1] - up[1] * e[0]};
  const double n1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  for (double& v : e1) v /= n1;
  const double e2[3] = {up[1] * e1[2] - up[2] * e1[1], up[2] * e1[0] - up[0] * e1[2],
                        up[0] * e1[1] - up[1] * e1[0]};
  auto dotp = [&](const double* v, std::size_t i) {
    return v[0] * double(s.x[i]) + v[1] * double(s.y[i]) + v[2] * double(s.z[i]);
  };
  // Column index pairs packed into one 64-bit key (32 bits each: 4e9 columns per axis).
  auto column = [&](std::size_t i) {
    const auto c1 = (unsigned long long)(long long)std::floor(dotp(e1, i) / dx);
    const auto c2 = (unsigned long long)(long long)std::floor(dotp(e2, i) / dx);
    return (c1 << 32) ^ (c2 & 0xFFFFFFFFull);
  };
  std::unordered_map<unsigned long long, double> top;
  for (std::size_t i = 0; i < n_fluid; ++i) {
    const double hgt = dotp(up, i);
    auto [it, fresh] = top.emplace(column(i), hgt);
    if (!fresh) it->second = std::max(it->second, hgt);
  }
  for (std::size_t i = 0; i < n_fluid; ++i) {
    const double depth = top[column(i)] + 0.5 * dx - dotp(up, i);
    s.rho[i] = P.eos.density(float(rho0 * g * depth));
  }
}

}  // namespace

Scene buildScene(const SceneConfig& cfg) {
  Scene sc;
  sc.cfg = cfg;
  const double dx = cfg.spacing;
  const double h = cfg.h_factor * dx;
  const KernelType kernel = kernelFromName(cfg.kernel);
  const double rho0 = cfg.rest_density;
  sc.fluid_mass = rho0 / latticeKernelSum(kernel, h, dx);
  ParticleStore& s = sc.particles;

  // Fluid blocks: lattice points at min + (i + 1/2) dx, minus obstacles and earlier blocks.
  // Each block tests only the obstacles and earlier blocks that overlap it (a list made once per
  // block): thousands of disjoint boxes cost boxes^2 box tests, not particles x boxes.
  for (std::size_t b = 0; b < cfg.fluids.size(); ++b) {
    const auto& f = cfg.fluids[b];
    auto overlaps = [&](const BoxRegion& o, double pad) {
      for (int a = 0; a < 3; ++a)
        if (!(o.min[a] - pad < f.box.max[a] && o.max[a] + pad > f.box.min[a])) return false;
      return true;
    };
    std::vector<const BoxRegion*> obstacles, earlier;
    for (const auto& o : cfg.obstacles)
      if (overlaps(o.box, 0.5 * dx)) obstacles.push_back(&o.box);
    for (std::size_t e = 0; e < b; ++e)
      if (overlaps(cfg.fluids[e].box, 0)) earlier.push_back(&cfg.fluids[e].box);
    const std::size_t before = s.size();
    const long long nx = latticeCount(f.box.min[0], f.box.max[0], dx);
    const long long ny = latticeCount(f.box.min[1], f.box.max[1], dx);
    const long long nz = latticeCount(f.box.min[2], f.box.max[2], dx);
    for (long long k = 0; k < nz; ++k)
      for (long long j = 0; j < ny; ++j)
        for (long long i = 0; i < nx; ++i) {
          const double x = f.box.min[0] + (i + 0.5) * dx, y = f.box.min[1] + (j + 0.5) * dx,
                       z = f.box.min[2] + (k + 0.5) * dx;
          bool blocked = false;
          for (const BoxRegion* o : obstacles) blocked |= inside(*o, x, y, z, 0.5 * dx);
          for (const BoxRegion* e : earlier) blocked |= inside(*e, x, y, z);
          if (blocked) continue;
          s.push(float(x), float(y), float(z), float(f.velocity[0]), float(f.velocity[1]),
                 float(f.velocity[2]), float(sc.fluid_mass), kFluid);
        }
    if (s.size() == before)
      throw ConfigError(fmt::format(
          "{}: fluid[{}] holds no particle: every lattice point of it lies inside an obstacle or "
          "an earlier fluid box ({} overlapping obstacle(s), {} earlier fluid box(es)); remove "
          "it or move it into the water",
          cfg.name, b, obstacles.size(), earlier.size()));
    sc.fluid_height = std::max(sc.fluid_height, f.box.max[2] - f.box.min[2]);
  }
  sc.n_fluid = s.size();
  for (const Emitter& e : cfg.emitters) sc.nozzles.push_back(nozzleLattice(e, dx));
  // Walls as thick as the support radius continue the fluid lattice and carry its mass, so a
  // fluid particle at a flat wall or in a corner sees exactly the rest density. Thinner walls
  // get Akinci volumes psi_b (mass 0 here, set by the solver).
  const int L_full = int(std::ceil(2.0 * h / dx - 1e-9));
  const int L = cfg.container_layers > 0 ? cfg.container_layers : L_full;
  const float wall_mass = L >= L_full ? float(sc.fluid_mass) : 0.0f;
  if (sc.n_fluid == 0 && cfg.emitters.empty())
    throw ConfigError(fmt::format("{}: the fluid blocks hold no particle at spacing {} m "
                                  "(particles.spacing larger than the blocks?)",
                                  cfg.name, dx));
  checkInDomain(cfg, s, 0, "fluid blocks");

  // Container: L layers of wall particles outside the inner faces, at (l + 1/2) dx.
  if (cfg.has_container) {
    const auto& c = cfg.container;
    Vec3d lo, n;
    for (int a = 0; a < 3; ++a) {
      lo[a] = c.min[a] - L * dx;
      n[a] = double(latticeCount(c.min[a], c.max[a], dx) + 2 * L);
    }
    const long long nz_top = cfg.container_open_top ? (long long)n[2] - L : (long long)n[2];
    for (long long k = 0; k < nz_top; ++k)
      for (long long j = 0; j < (long long)n[1]; ++j)
        for (long long i = 0; i < (long long)n[0]; ++i) {
          const bool wall = i < L || j < L || k < L || i >= (long long)n[0] - L ||
                            j >= (long long)n[1] - L || k >= (long long)n[2] - L;
          if (!wall) continue;
          s.push(float(lo[0] + (i + 0.5) * dx), float(lo[1] + (j + 0.5) * dx),
                 float(lo[2] + (k + 0.5) * dx), 0, 0, 0, wall_mass, kBoundary);
        }
    checkInDomain(cfg, s, sc.n_fluid, "container walls (container.min/max with container.layers)");
  }
  // Obstacles: a shell of L layers just inside each box's faces.
  for (const auto& o : cfg.obstacles) {
    const long long nx = std::max(1LL, latticeCount(o.box.min[0], o.box.max[0], dx));
    const long long ny = std::max(1LL, latticeCount(o.box.min[1], o.box.max[1], dx));
    const long long nz = std::max(1LL, latticeCount(o.box.min[2], o.box.max[2], dx));
    const std::size_t from = s.size();
    for (long long k = 0; k < nz; ++k)
      for (long long j = 0; j < ny; ++j)
        for (long long i = 0; i < nx; ++i) {
          const bool shell = i < L || j < L || k < L || i >= nx - L || j >= ny - L || k >= nz - L;
          if (!shell) continue;
          s.push(float(o.box.min[0] + (i + 0.5) * dx), float(o.box.min[1] + (j + 0.5) * dx),
                 float(o.box.min[2] + (k + 0.5) * dx), 0, 0, 0, wall_mass, kBoundary);
        }
    checkInDomain(cfg, s, from, "obstacles");
  }
  sc.n_boundary = s.size() - sc.n_fluid;

  // Speed of sound from the expected maximum speed (Becker & Teschner 2007: c0 ~ 10 v_max
  // keeps density variation near 1%).
  const double g = std::sqrt(cfg.gravity[0] * cfg.gravity[0] + cfg.gravity[1] * cfg.gravity[1] +
                             cfg.gravity[2] * cfg.gravity[2]);
  double vmax_init = 0;
  for (const auto& f : cfg.fluids)
    vmax_init = std::max(vmax_init, std::sqrt(f.velocity[0] * f.velocity[0] +
                                              f.velocity[1] * f.velocity[1] +
                                              f.velocity[2] * f.velocity[2]));
  for (std::size_t i = 0; i < cfg.emitters.size(); ++i)
    vmax_init = std::max(vmax_init, emitterMaxSpeed(cfg, cfg.emitters[i], sc.nozzles[i]));
  sc.max_speed = cfg.max_speed > 0 ? cfg.max_speed
                                   : std::max(std::sqrt(2.0 * g * sc.fluid_height), vmax_init);
  if (sc.max_speed <= 0) sc.max_speed = 1.0;
  const double c0 = cfg.sound_speed_factor * sc.max_speed;

  PhysicsParams& P = sc.phys;
  P.h = float(h);
  P.support2 = float(4.0 * h * h);
  P.eos = TaitEos::make(float(rho0), float(c0), cfg.gamma, cfg.clamp_negative_pressure);
  P.c0 = float(c0);
  P.alpha = float(cfg.viscosity_alpha);
  P.visc_eps = float(0.01 * h * h);
  P.gravity = Vec3{float(cfg.gravity[0]), float(cfg.gravity[1]), float(cfg.gravity[2])};
  P.domain_min = Vec3{float(cfg.domain.min[0]), float(cfg.domain.min[1]), float(cfg.domain.min[2])};
  P.domain_max = Vec3{float(cfg.domain.max[0]), float(cfg.domain.max[1]), float(cfg.domain.max[2])};
  P.density_max = float(cfg.density_max_ratio * rho0);
  P.density_min = float(cfg.density_min_ratio * rho0);
  P.kernel = kernel;
  P.outflow_remove = cfg.outflow == "remove" ? 1u : 0u;
  P.grid = makeGrid(cfg.domain.min, cfg.domain.max, 2.0 * h);
  // Density evolution (kernels/density_rate.cuh): D_i = 2 delta h c0 sum_j psi_ij (-F_ij) V_j,
  // and the hydrostatic density gradient rho0 g / c0^2 of Fourtakas et al.'s psi.
  P.density_rate = densityRateOf(cfg);
  P.diffusion = float(2.0 * cfg.density_diffusion_coefficient * h * c0);
  const double hg = rho0 / (c0 * c0);
  P.hydrostatic_drho =
      Vec3{float(hg * cfg.gravity[0]), float(hg * cfg.gravity[1]), float(hg * cfg.gravity[2])};
  if (continuityDensity(P.density_rate)) setHydrostaticDensity(s, sc.n_fluid, P, dx);
  // Wall density in the fluid density sum (kernels/pair_terms.cuh, extrapolatedWallDensity).
  P.wall_density =
      cfg.wall_density == "extrapolated" ? WallDensity::kExtrapolated : WallDensity::kRest;
  // Particle shifting (kernels/shifting.cuh): D = A h |v| dt, and the anti-clumping weight
  // W_ij / W(dx) of Sun et al. 2017.
  P.shifting = cfg.shifting == "fickian" ? Shifting::kFickian : Shifting::kNone;
  P.shift_coefficient = float(cfg.shifting_coefficient * h);
  P.shift_inv_w_dx = float(1.0 / kernelValue(kernel, h, dx));
  P.shift_divergence = float(cfg.shifting_surface_divergence);
  // Collision boxes: the container's inner faces and each obstacle's faces (the boundary
  // particles sit half a spacing behind them).
  auto v3 = [](const Vec3d& a, double d) {
    return Vec3{float(a[0] + d), float(a[1] + d), float(a[2] + d)};
  };
  // Collision surfaces sit where the fluid lattice starts, one spacing from the first wall
  // layer: a particle put back there has about the rest density (on the face itself it would be
  // half a spacing from the wall particles, and the stiff equation of state would shoot it off).
  const double margin = 0.5 * dx;
  P.walls.count = 0;
  if (cfg.has_container)
    P.walls.box[P.walls.count++] = CollisionBox{
        v3(cfg.container.min, margin), v3(cfg.container.max, -margin), 1,
        cfg.container_open_top ? 1 : 0, cfg.container_open_top && cfg.outflow == "remove" ? 1 : 0};
  if (cfg.obstacles.size() + P.walls.count > std::size_t(kMaxCollisionBoxes))
    throw ConfigError(fmt::format("{}: at most {} obstacles are supported", cfg.name,
                                  kMaxCollisionBoxes - P.walls.count));
  for (const auto& o : cfg.obstacles)
    P.walls.box[P.walls.count++] = CollisionBox{v3(o.box.min, -margin), v3(o.box.max, margin), 0, 0, 0};
  sc.surf.com_threshold = float(cfg.surface_com_threshold);
  sc.surf.min_neighbours = cfg.surface_min_neighbours;
  return sc;
}

}  // namespace sph
