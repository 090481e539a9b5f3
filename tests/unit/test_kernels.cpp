// Smoothing kernels: normalisation, symmetry, gradient consistency; Tait equation of state.
#include <gtest/gtest.h>

#include <cmath>

#include "core/scene.h"
#include "eos.cuh"
#include "smoothing.cuh"

using namespace sph;

namespace {

// 3D integral of W by radial quadrature: int_0^{2h} 4 pi r^2 W(r) dr (midpoint rule, fine).
template <class K>
double integral(const K& k, double h) {
  const int n = 200000;
  const double dr = 2.0 * h / n;
  double s = 0;
  for (int i = 0; i < n; ++i) {
    const double r = (i + 0.5) * dr;
    s += 4.0 * M_PI * r * r * k.W(float(r * r)) * dr;
  }
  return s;
}

template <class K>
void checkKernel(const K& k, double h) {
  EXPECT_NEAR(integral(k, h), 1.0, 2e-5);
  EXPECT_EQ(k.W(float(4.0 * h * h)), 0.0f) << "W must vanish at the support radius";
  EXPECT_EQ(k.W(float(5.0 * h * h)), 0.0f);
  EXPECT_GT(k.W(0.0f), k.W(float(0.25 * h * h)));
  // gradFactor * r is dW/dr: compare with a central difference of W(r).
  for (double q : {0.1, 0.5, 0.9, 1.0, 1.1, 1.5, 1.9}) {
    const double r = q * h, e = 1e-4 * h;
    const double dwdr = (k.W(float((r + e) * (r + e))) - k.W(float((r - e) * (r - e)))) / (2 * e);
    const double g = k.gradFactor(float(r * r)) * r;
    EXPECT_NEAR(g, dwdr, 2e-3 * std::abs(dwdr) + 1e-3 * k.sigma / h) << "q=" << q;
    EXPECT_LT(g, 0.0) << "W must decrease with r (q=" << q << ")";
  }
  EXPECT_EQ(k.gradFactor(float(4.0 * h * h)), 0.0f);
}

// Sum over a full lattice of grad W(r_i - r_j) for one particle, and of W for the density.
template <class K>
void latticeSums(const K& k, double h, double dx, double& gx, double& gy, double& gz,
                 double off) {
  gx = gy = gz = 0;
  const int n = int(std::ceil(2 * h / dx)) + 1;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int l = -n; l <= n; ++l) {
        // particle i sits at (off, 0, 0) inside the lattice cell; r = x_i - x_j
        const double rx = off - i * dx, ry = -j * dx, rz = -l * dx;
        const float f = k.gradFactor(float(rx * rx + ry * ry + rz * rz));
        gx += f * rx;
        gy += f * ry;
        gz += f * rz;
      }
}

}  // namespace

TEST(Kernels, CubicSplineNormalisedAndConsistent) {
  for (double h : {0.01, 0.024, 1.0}) checkKernel(CubicSpline::make(float(h)), h);
}

TEST(Kernels, WendlandC2NormalisedAndConsistent) {
  for (double h : {0.01, 0.04, 1.0}) checkKernel(WendlandC2::make(float(h)), h);
}

TEST(Kernels, GradientIsAntisymmetricAndSumsToZeroOnALattice) {
  const double dx = 0.02, h = 1.2 * dx;
  const auto k = CubicSpline::make(float(h));
  double gx, gy, gz;
  latticeSums(k, h, dx, gx, gy, gz, 0.0);
  const double scale = k.sigma / h;  // magnitude of one gradient term
  EXPECT_NEAR(gx, 0.0, 1e-5 * scale);
  EXPECT_NEAR(gy, 0.0, 1e-5 * scale);
  EXPECT_NEAR(gz, 0.0, 1e-5 * scale);
  // Antisymmetry: grad W(r) = -grad W(-r) term by term, so a displaced particle gets a
  // restoring (non-zero) sum along the displacement only.
  latticeSums(k, h, dx, gx, gy, gz, 0.3 * dx);
  EXPECT_NE(gx, 0.0);
  EXPECT_NEAR(gy, 0.0, 1e-5 * scale);
  EXPECT_NEAR(gz, 0.0, 1e-5 * scale);
}

TEST(Kernels, LatticeMassGivesRestDensity) {
  for (auto kt : {KernelType::kCubicSpline, KernelType::kWendlandC2}) {
    const double dx = 0.01, h = (kt == KernelType::kCubicSpline ? 1.2 : 2.0) * dx;
    const double sum = latticeKernelSum(kt, h, dx);
    // The lattice sum approximates 1 / dx^3 (partition of unity) within a few percent.
    EXPECT_NEAR(sum * dx * dx * dx, 1.0, 0.05);
  }
}

TEST(Eos, TaitPressure) {
  const auto eos = TaitEos::make(1000.0f, 30.0f, 7, true);
  EXPECT_FLOAT_EQ(eos.B, 1000.0f * 900.0f / 7.0f);
  EXPECT_EQ(eos.pressure(1000.0f), 0.0f);
  EXPECT_NEAR(eos.pressure(1010.0f), eos.B * (std::pow(1.01, 7.0) - 1.0), 1e-3 * eos.B);
  EXPECT_EQ(eos.pressure(990.0f), 0.0f) << "negative pressure clamped";
  const auto free_eos = TaitEos::make(1000.0f, 30.0f, 7, false);
  EXPECT_LT(free_eos.pressure(990.0f), 0.0f);
  const auto g1 = TaitEos::make(1000.0f, 30.0f, 1, false);
  EXPECT_NEAR(g1.pressure(1010.0f), g1.B * 0.01, 1e-3 * g1.B);
}
