// The continuity density and its diffusion terms (kernels/density_rate.cuh) through the CPU
// backend's fluid density pass: against a reference written out here in double precision from
// the formulas (kernel gradient included), conservation of sum V_i rho_i by the diffusion,
// Fourtakas et al.'s term vanishing for water at hydrostatic rest where Molteni's does not, and
// the scene keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "density_rate.cuh"
#include "solver/solver.h"

using namespace sph;

namespace {

constexpr double kH = 0.02, kC0 = 20.0, kRho0 = 1000.0, kDelta = 0.1, kG = -9.81;

PhysicsParams params(DensityRate rate) {
  PhysicsParams P{};
  P.h = float(kH);
  P.support2 = float(4 * kH * kH);
  P.c0 = float(kC0);
  P.eos = TaitEos::make(float(kRho0), P.c0, 7, true);
  P.alpha = 0.0f;
  P.visc_eps = float(0.01 * kH * kH);
  P.gravity = Vec3{0, 0, float(kG)};
  P.domain_min = Vec3{-1, -1, -1};
  P.domain_max = Vec3{1, 1, 1};
  P.density_max = 1e9f;
  P.kernel = KernelType::kCubicSpline;
  P.grid = makeGrid({-1, -1, -1}, {1, 1, 1}, 2 * kH);
  P.density_rate = rate;
  P.diffusion = float(2 * kDelta * kH * kC0);
  P.hydrostatic_drho = Vec3{0, 0, float(kRho0 * kG / (kC0 * kC0))};
  return P;
}

// dW/dr of the cubic spline (Monaghan 1992), sigma = 1 / (pi h^3), written out independently.
double dWdr(double r) {
  const double q = r / kH, sigma = 1.0 / (M_PI * kH * kH * kH);
  if (q < 1) return sigma * (-3.0 * q + 2.25 * q * q) / kH;
  if (q < 2) return sigma * (-0.75 * (2 - q) * (2 - q)) / kH;
  return 0.0;
}

// drho_i/dt from the formulas of density_rate.cuh in double precision.
double referenceRate(const ParticleStore& s, std::size_t i, DensityRate rate) {
  double d = 0;
  for (std::size_t j = 0; j < s.size(); ++j) {
    const double r[3] = {double(s.x[i]) - s.x[j], double(s.y[i]) - s.y[j], double(s.z[i]) - s.z[j]};
    const double rr = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    if (j == i || rr >= 2 * kH) continue;
    const bool fluid_j = s.kind[j] == kFluid;
    double grad[3];  // grad_i W_ij = dW/dr r_ij / |r_ij|
    for (int a = 0; a < 3; ++a) grad[a] = dWdr(rr) * r[a] / rr;
    const double vj[3] = {fluid_j ? double(s.vx[j]) : 0.0, fluid_j ? double(s.vy[j]) : 0.0,
                          fluid_j ? double(s.vz[j]) : 0.0};
    const double vij[3] = {s.vx[i] - vj[0], s.vy[i] - vj[1], s.vz[i] - vj[2]};
    d += s.mass[j] * (vij[0] * grad[0] + vij[1] * grad[1] + vij[2] * grad[2]);
    if (!fluid_j || rate == DensityRate::kContinuity) continue;
    double psi = double(s.rho[j]) - s.rho[i];
    // Fourtakas: minus the hydrostatic difference rho0 g . (x_j - x_i) / c0^2 (g along z).
    if (rate == DensityRate::kFourtakas) psi -= kRho0 * kG * (-r[2]) / (kC0 * kC0);
    const double rji_grad = -(r[0] * grad[0] + r[1] * grad[1] + r[2] * grad[2]);
    d += 2 * kDelta * kH * kC0 * psi * rji_grad / (rr * rr) * s.mass[j] / s.rho[j];
  }
  return d;
}

// One fluid density pass advancing by dt; the store comes back in sorted order.
ParticleStore advance(const ParticleStore& in, const PhysicsParams& P, float dt) {
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(P, SurfaceParams{0.25f, 20});
  b->upload(in);
  b->buildNeighbours();
  b->setDensityStep(dt);
  b->computeFluidDensity(Pieces::kAll);
  ParticleStore out;
  b->download(out);
  return out;
}

// V_i times the diffusion of pair (i, j) for a rate chosen at run time.
double weightedPair(DensityRate rate, const PhysicsParams& P, Vec3 r, float g, float rho_i,
                    float rho_j, float vol_i, float vol_j) {
  const float d = rate == DensityRate::kMolteni
                      ? pairDensityDiffusion<DensityRate::kMolteni>(P, r, g, rho_i, rho_j, vol_j)
                      : pairDensityDiffusion<DensityRate::kFourtakas>(P, r, g, rho_i, rho_j, vol_j);
  return double(vol_i) * d;
}

// A clump of fluid and a few wall particles with random densities and velocities.
ParticleStore clump(std::size_t n, unsigned seed, double size, float speed) {
  ParticleStore s;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, float(size)), uv(-speed, speed), ur(990, 1010);
  const float m0 = float(kRho0 * std::pow(0.8 * kH, 3));
  for (std::size_t i = 0; i < n; ++i) {
    const bool wall = i % 7 == 3;
    s.push(u(rng), u(rng), u(rng), uv(rng), uv(rng), uv(rng),
           m0 * (0.9f + 0.2f * u(rng) / float(size)), wall ? kBoundary : kFluid);
    s.rho.back() = ur(rng);  // walls too: their density must not enter the diffusion
  }
  return s;
}

}  // namespace

TEST(DensityDiffusion, RateMatchesIndependentReference) {
  // 24 particles within 1.5 support radii, 1/7 of them walls whose stored velocities must be
  // ignored (walls are at rest); the pass advances rho by dt drho/dt from the densities of
  // before it.
  const ParticleStore s = clump(24, 5u, 1.5 * 2 * kH, 0.02f);
  const float dt = 1e-3f;
  for (DensityRate rate :
       {DensityRate::kContinuity, DensityRate::kMolteni, DensityRate::kFourtakas}) {
    SCOPED_TRACE("rate " + std::to_string(int(rate)));
    const ParticleStore out = advance(s, params(rate), dt);
    double worst = 0, largest = 0;
    for (std::size_t k = 0; k < out.size(); ++k) {
      const std::size_t i = out.id[k];
      if (s.kind[i] != kFluid) {
        EXPECT_EQ(out.rho[k], s.rho[i]) << "a wall's density is not the pass's to change";
        continue;
      }
      const double ref = double(s.rho[i]) + dt * referenceRate(s, i, rate);
      worst = std::max(worst, std::fabs(out.rho[k] - ref));
      largest = std::max(largest, std::fabs(ref - s.rho[i]));
      EXPECT_EQ(out.p[k], params(rate).eos.pressure(out.rho[k]));
    }
    std::printf("    rate %d: largest |drho| = %.4g kg/m^3, max |error| = %.3g kg/m^3\n", int(rate),
                largest, worst);
    EXPECT_GT(largest, 0.1) << "the configuration must exercise the term";
    // rho ~ 1000 in float: 6e-5 per rounding; the sums of ~20 terms add a few of them.
    EXPECT_LE(worst, 1e-3 * largest + 5e-4);
  }
}

TEST(DensityDiffusion, NoneAddsNothingAndSummationIgnoresTheStep) {
  // At rest (v = 0) the continuity term vanishes: with no diffusion the densities, however
  // uneven, stay as they are, bitwise; Molteni's term evens them out.
  ParticleStore s = clump(200, 9u, 4 * kH, 0.0f);
  const ParticleStore none = advance(s, params(DensityRate::kContinuity), 1e-3f);
  const ParticleStore molteni = advance(s, params(DensityRate::kMolteni), 1e-3f);
  std::size_t changed = 0;
  for (std::size_t k = 0; k < none.size(); ++k) {
    EXPECT_EQ(none.rho[k], s.rho[none.id[k]]);
    changed += molteni.kind[k] == kFluid && molteni.rho[k] != s.rho[molteni.id[k]];
  }
  EXPECT_GT(changed, 100u);
  // The summation density is a function of the positions: the step changes nothing.
  const ParticleStore a = advance(s, params(DensityRate::kSummation), 0.0f);
  const ParticleStore b = advance(s, params(DensityRate::kSummation), 1e-3f);
  EXPECT_EQ(std::memcmp(a.rho.data(), b.rho.data(), 4 * a.size()), 0);
}

TEST(DensityDiffusion, PairTermIsAntisymmetricAndConservesMass) {
  // sum over the fluid of V_i D_i = 0: each pair's V_i D_ij = -V_j D_ji (to rounding), and the
  // whole pass over a random cloud with walls (which take no part) conserves sum V_i rho_i.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  for (DensityRate rate : {DensityRate::kMolteni, DensityRate::kFourtakas}) {
    const PhysicsParams P = params(rate);
    const auto k = CubicSpline::make(P.h);
    for (int t = 0; t < 1000; ++t) {
      const Vec3 r{float(kH) * u(rng), float(kH) * u(rng), float(kH) * u(rng)};
      const float g = k.gradFactor(norm2(r));
      const float rho_i = 1000 + 10 * u(rng), rho_j = 1000 + 10 * u(rng);
      const float vol_i = 5e-7f * (1.5f + u(rng)), vol_j = 5e-7f * (1.5f + u(rng));
      const double ij = weightedPair(rate, P, r, g, rho_i, rho_j, vol_i, vol_j);
      const double ji =
          weightedPair(rate, P, Vec3{-r.x, -r.y, -r.z}, g, rho_j, rho_i, vol_j, vol_i);
      ASSERT_LE(std::fabs(ij + ji), 1e-6 * std::fabs(ij) + 1e-30) << "pair " << t;
    }
    const ParticleStore s = clump(3000, 11u, 8 * kH, 0.0f);
    const float dt = 1e-3f;
    const ParticleStore out = advance(s, P, dt);
    double sum = 0, sum_abs = 0;
    for (std::size_t q = 0; q < out.size(); ++q) {
      if (out.kind[q] != kFluid) continue;
      const std::size_t i = out.id[q];
      const double vdr = double(s.mass[i]) / s.rho[i] * (double(out.rho[q]) - s.rho[i]);
      sum += vdr;
      sum_abs += std::fabs(vdr);
    }
    std::printf("    rate %d: |sum V drho| / sum |V drho| = %.3g\n", int(rate),
                std::fabs(sum) / sum_abs);
    EXPECT_GT(sum_abs, 0.0);
    // Each drho carries a float rounding of rho ~ 1000 (6e-5 kg/m^3) against |drho| ~ 1.
    EXPECT_LE(std::fabs(sum), 1e-4 * sum_abs);
  }
}

TEST(DensityDiffusion, FourtakasHasNoFluxAtHydrostaticRest) {
  // The tank of configs/validation/hydrostatic_tank.toml starts at the hydrostatic density
  // (sph.density = "continuity"); at rest only the diffusion changes it. Molteni's term moves
  // density at the floor and the free surface, where the neighbourhood is one-sided; Fourtakas
  // et al.'s, on the density minus its hydrostatic part, nearly nothing (what is left comes from
  // the Tait curvature, about (1 - 1/gamma) p / B of the hydrostatic difference).
  const std::string path =
      std::string(SPH_SOURCE_DIR) + "/configs/validation/hydrostatic_tank.toml";
  double largest[2] = {0, 0};
  const char* names[2] = {"molteni", "fourtakas"};
  for (int m = 0; m < 2; ++m) {
    const SceneConfig cfg =
        loadScene(path, {"output.interval=0", "sph.density=\"continuity\"",
                         std::string("sph.density_diffusion=\"") + names[m] + "\""});
    Scene sc = buildScene(cfg);
    computeBoundaryMasses(sc.particles, sc.phys, cfg.rest_density);
    const ParticleStore& s = sc.particles;
    double rho_bottom = 0, rho_top = 1e9;
    for (std::size_t i = 0; i < sc.n_fluid; ++i) {
      rho_bottom = std::max(rho_bottom, double(s.rho[i]));
      rho_top = std::min(rho_top, double(s.rho[i]));
    }
    // Hydrostatic start: rho0 g H / c0^2 between the floor layer and the surface layer.
    const double c0 = sc.phys.c0, dx = cfg.spacing;
    EXPECT_NEAR(rho_bottom - rho_top, kRho0 * 9.81 * (0.2 - dx) / (c0 * c0),
                0.05 * 9.81 * 0.2 / (c0 * c0) * kRho0);
    const float dt = 1e-3f;
    const ParticleStore out = advance(s, sc.phys, dt);
    for (std::size_t q = 0; q < out.size(); ++q)
      if (out.kind[q] == kFluid)
        largest[m] = std::max(largest[m], std::fabs(double(out.rho[q]) - s.rho[out.id[q]]) / dt);
  }
  std::printf("    hydrostatic rest: max |D_i| molteni %.4g, fourtakas %.4g kg/m^3/s\n", largest[0],
              largest[1]);
  EXPECT_GT(largest[0], 1.0);
  EXPECT_LT(largest[1], 0.1 * largest[0]);
}

TEST(DensityDiffusion, SceneKeysAreChecked) {
  const std::string base = R"(
[domain]
min = [0, 0, 0]
max = [1, 1, 1]
[particles]
spacing = 0.05
[[fluid]]
min = [0, 0, 0]
max = [0.5, 0.5, 0.5]
)";
  auto message = [&](const std::vector<std::string>& sets) {
    try {
      parseScene(base, "diffusion.toml", sets);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto contains = [](const std::string& m, const std::string& part) {
    return m.find(part) != std::string::npos;
  };
  const SceneConfig d = parseScene(base, "diffusion.toml");
  EXPECT_EQ(d.density, "summation");
  EXPECT_EQ(d.density_diffusion, "none");
  EXPECT_EQ(d.density_diffusion_coefficient, 0.1);
  EXPECT_EQ(buildScene(d).phys.density_rate, DensityRate::kSummation);
  std::string m = message({"sph.density_diffusion=\"molteny\""});
  EXPECT_TRUE(contains(m, "sph.density_diffusion") && contains(m, "molteni")) << m;
  m = message({"sph.density=\"sum\""});
  EXPECT_TRUE(contains(m, "sph.density") && contains(m, "allowed values: summation, continuity")) << m;
  m = message({"sph.density=\"continuity\"", "sph.density_diffusion_coefficient=0"});
  EXPECT_TRUE(contains(m, "sph.density_diffusion_coefficient") && contains(m, "(0, 1]")) << m;
  m = message({"sph.density_diffusion_coefficient=1.5"});
  EXPECT_TRUE(contains(m, "sph.density_diffusion_coefficient")) << m;
  m = message({"sph.density_diffusion=\"fourtakas\""});
  EXPECT_TRUE(contains(m, "diffusion.toml: sph.density_diffusion:") &&
              contains(m, "sph.density = \"continuity\""))
      << m;
  m = message({"sph.density=\"continuity\"", "solver.method=\"pcisph\""});
  EXPECT_TRUE(contains(m, "diffusion.toml: sph.density:") && contains(m, "PCISPH")) << m;
  const SceneConfig f =
      parseScene(base, "diffusion.toml",
                 {"sph.density=\"continuity\"", "sph.density_diffusion=\"fourtakas\"",
                  "sph.density_diffusion_coefficient=0.05"});
  const Scene sc = buildScene(f);
  EXPECT_EQ(sc.phys.density_rate, DensityRate::kFourtakas);
  EXPECT_FLOAT_EQ(sc.phys.diffusion, float(2 * 0.05 * sc.phys.h * sc.phys.c0));
  const SceneConfig back = parseScene(resolvedSceneToml(f), "resolved.toml");
  EXPECT_EQ(back.density, "continuity");
  EXPECT_EQ(back.density_diffusion, "fourtakas");
  EXPECT_EQ(back.density_diffusion_coefficient, 0.05);
}
