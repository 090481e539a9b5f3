// sph.shifting = "fickian" (kernels/shifting.cuh): the pair term on the rest lattice (no shift
// inside, the free-surface detector's values in the bulk and the top layer), its antisymmetry,
// and the integration without a gradient being the unshifted one.
#include <gtest/gtest.h>

#include <cmath>

#include "shifting.cuh"

using namespace sph;

namespace {

constexpr float kDx = 0.01f, kRho0 = 1000.0f;

PhysicsParams latticeParams() {
  PhysicsParams P{};
  P.h = 1.2f * kDx;
  P.support2 = 4.0f * P.h * P.h;
  P.eos = TaitEos::make(kRho0, 20.0f, 7, true);
  P.shifting = Shifting::kFickian;
  P.shift_coefficient = 4.0f * P.h;
  P.shift_inv_w_dx = 1.0f / CubicSpline::make(P.h).W(kDx * kDx);
  P.shift_divergence = 2.5f;
  P.walls.count = 0;
  return P;
}

// The sums of a particle at the origin over the lattice points (a, b, c) dx with c <= top,
// without the point (vacancy, 0, 0) when vacancy != 0.
ShiftSums latticeSums(const PhysicsParams& P, int top, int vacancy = 0) {
  const CubicSpline k = CubicSpline::make(P.h);
  const float m = kRho0 * kDx * kDx * kDx;
  ShiftSums acc;
  for (int a = -3; a <= 3; ++a)
    for (int b = -3; b <= 3; ++b)
      for (int c = -3; c <= top; ++c) {
        if (vacancy != 0 && a == vacancy && b == 0 && c == 0) continue;
        const Vec3 xj{a * kDx, b * kDx, c * kDx};
        const Vec3 r = Vec3{0, 0, 0} - xj;
        const float r2 = norm2(r);
        if (r2 < P.support2) shiftingTerm(k, P, acc, r, r2, k.gradFactor(r2), m);
      }
  return acc;
}

}  // namespace

TEST(Shifting, NoShiftInsideTheRestLattice) {
  const PhysicsParams P = latticeParams();
  const ShiftSums in = latticeSums(P, 3);
  // Every pair has its mirror image: the gradient cancels to rounding (|grad W| ~ 1 / h).
  EXPECT_LT(std::sqrt(norm2(in.grad_c)), 1e-4f / P.h);
  EXPECT_NEAR(in.div_r, 2.945f, 0.005f);  // 3 in the continuum limit
  EXPECT_GE(in.div_r, P.shift_divergence);
  // The second layer below a free surface is still inside.
  const ShiftSums second = latticeSums(P, 1);
  EXPECT_NEAR(second.div_r, 2.90f, 0.005f);
  EXPECT_GE(second.div_r, P.shift_divergence);
}

TEST(Shifting, TheFreeSurfaceDoesNotShift) {
  const PhysicsParams P = latticeParams();
  const ShiftSums top = latticeSums(P, 0);
  EXPECT_NEAR(top.div_r, 2.05f, 0.005f);
  // The gradient points into the fluid (down); shifting down it would push the particle out.
  EXPECT_LT(top.grad_c.z, -0.3f / P.h);
  const Vec3 g = shiftGradient(P, top);
  EXPECT_EQ(g.x, 0.0f);
  EXPECT_EQ(g.y, 0.0f);
  EXPECT_EQ(g.z, 0.0f);
}

TEST(Shifting, MovesIntoAVacancy) {
  // The neighbour at +dx is missing: the kernel sum falls towards +x, so grad C points to -x and
  // the shift -A h |v| dt grad C moves the particle into the void.
  const PhysicsParams P = latticeParams();
  const ShiftSums s = latticeSums(P, 3, 1);
  EXPECT_GE(s.div_r, P.shift_divergence) << "one vacancy does not make a free surface";
  const Vec3 g = shiftGradient(P, s);
  EXPECT_LT(g.x, -0.1f / P.h);
  EXPECT_LT(std::abs(g.y), 1e-4f / P.h);
  EXPECT_LT(std::abs(g.z), 1e-4f / P.h);
  const float dt = 1e-4f;
  Vec3 x{0.0f, 0.0f, 0.0f}, v{0.0f, 0.0f, 0.2f};
  integrateShiftedParticle(P, dt, Vec3{0, 0, 0}, g, x, v);
  const float d = P.shift_coefficient * 0.2f * dt;  // A h |v| dt
  EXPECT_NEAR(x.x, -d * g.x, 1e-6f * kDx);
  EXPECT_GT(x.x, 0.0f);
  EXPECT_FLOAT_EQ(x.z, dt * 0.2f);
}

TEST(Shifting, PairTermIsAntisymmetric) {
  const PhysicsParams P = latticeParams();
  const CubicSpline k = CubicSpline::make(P.h);
  const Vec3 xi{0.0013f, -0.0042f, 0.0071f}, xj{-0.0031f, 0.0022f, 0.0019f};
  const float m = kRho0 * kDx * kDx * kDx;
  ShiftSums a, b;
  const Vec3 rij = xi - xj, rji = xj - xi;
  shiftingTerm(k, P, a, rij, norm2(rij), k.gradFactor(norm2(rij)), m);
  shiftingTerm(k, P, b, rji, norm2(rji), k.gradFactor(norm2(rji)), m);
  EXPECT_EQ(a.grad_c.x, -b.grad_c.x);
  EXPECT_EQ(a.grad_c.y, -b.grad_c.y);
  EXPECT_EQ(a.grad_c.z, -b.grad_c.z);
  EXPECT_EQ(a.div_r, b.div_r);
  EXPECT_GT(a.div_r, 0.0f);
  // The self pair contributes nothing.
  ShiftSums self;
  shiftingTerm(k, P, self, Vec3{0, 0, 0}, 0.0f, k.gradFactor(0.0f), m);
  EXPECT_EQ(self.div_r, 0.0f);
  EXPECT_EQ(self.grad_c.x, 0.0f);
}

TEST(Shifting, ZeroGradientIsThePlainIntegration) {
  const PhysicsParams P = latticeParams();
  Vec3 x1{0.02f, 0.03f, 0.04f}, v1{0.3f, -0.2f, 0.1f};
  Vec3 x2 = x1, v2 = v1;
  const Vec3 a{0.5f, 0.0f, -9.81f};
  integrateParticle(P.walls, 1e-4f, a, x1, v1);
  integrateShiftedParticle(P, 1e-4f, a, Vec3{0, 0, 0}, x2, v2);
  EXPECT_EQ(x1.x, x2.x);
  EXPECT_EQ(x1.y, x2.y);
  EXPECT_EQ(x1.z, x2.z);
  EXPECT_EQ(v1.z, v2.z);
}
