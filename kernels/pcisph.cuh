// Predictive-corrective incompressible SPH (PCISPH; Solenthaler & Pajarola 2009), the
// per-particle and per-pair math shared by the CPU and CUDA backends. The step order lives in
// src/solver/solver.cpp (Simulation::stepPcisph); the stages are Backend methods.
//
// Choices, consistent with the WCSPH path:
//  - Pressure force: the WCSPH pair form -m_j (p_i + p_j) / (rho_i rho_j) grad W_ij
//    (pairAcceleration, pressure only) with rho_i = rho_j = rho0, the densities the correction
//    factor delta is derived for (Solenthaler eq. 8), at the positions of the start of the step.
//  - Walls: boundary particles enter the predicted density with their masses (psi_b) at their
//    fixed positions; their pressure is the Adami et al. (2012) extrapolation of the fluid's
//    current PCISPH pressure (computeWallPressure, recomputed every iteration).
//  - Pressure: from 0 in every step (the paper) or warm-started from the previous step
//    (solver.warm_start); the density pass at the start of the step is predictedDensity with
//    delta = 0 at x* = x (predict(0)), which keeps the pressure.
//  - Free surface: the accumulated pressure is clamped at 0 (as eos.clamp_negative does for
//    WCSPH), and the convergence error counts compression only: summation density is
//    deficient within one support radius of the surface, where no pressure can fix it.
#pragma once

#include "common.cuh"
#include "params.cuh"

namespace sph {

struct PcisphParams {
  float delta;     // Solenthaler eq. 8 for this step's dt, relaxed: p += delta (rho* - rho0)
  float rho0;
  float inv_rho0;
  float carry;     // 1: continue from the current pressure; 0: start from 0 (first iteration
                   // of a step without solver.warm_start)
};

// Sum over a full prototype neighbourhood (the fluid's cubic lattice of spacing dx) of
// |grad W|^2; the lattice is symmetric, so sum grad W = 0 and only this term of eq. 8 remains.
template <class Kernel>
inline double latticeGradSquareSum(const Kernel& k, double h, double dx) {
  const int n = int(2.0 * h / dx) + 1;
  double sum = 0;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int l = -n; l <= n; ++l) {
        const double r2 = double(i * i + j * j + l * l) * dx * dx;
        if (r2 == 0.0 || r2 >= 4.0 * h * h) continue;
        const double g = double(k.gradFactor(float(r2)));  // |grad W| = |g| r
        sum += g * g * r2;
      }
  return sum;
}

// Relaxation of the pressure update (damped Jacobi). Eq. 8's delta is the exact correction for
// one particle whose neighbours keep their pressure; applied to all particles at once it is
// Jacobi with omega = 1, where the error mode whose neighbour corrections add to the particle's
// own (and next to walls, whose Adami pressure follows the fluid's) is not damped: measured on a
// 10-particle-wide column at H/dx = 40, the largest compression alternated between two
// particles from one iteration to the next, solves ran to 12-39 iterations, the pressure built
// in the meantime reached 3-7 times hydrostatic and the column blew up within 1 s. omega = 0.5
// (as IISPH's relaxed Jacobi, Ihmsen et al. 2014) converges monotonically there in 7-8.
constexpr double kPcisphRelaxation = 0.5;

// Solenthaler & Pajarola 2009, eq. 8 with beta = 2 (m dt / rho0)^2:
//   delta = -1 / (beta (-sum grad W . sum grad W - sum grad W . grad W)) = 1 / (beta S),
// times kPcisphRelaxation.
inline float pcisphDelta(double grad_square_sum, double mass, double dt, double rho0) {
  const double beta = 2.0 * (mass * dt / rho0) * (mass * dt / rho0);
  return float(kPcisphRelaxation / (beta * grad_square_sum));
}

// Prediction of one fluid particle: v* = v + dt a (a = non-pressure + pressure acceleration so
// far), x* = x + dt v*, and the wall collisions of the real step (integrateParticle).
SPH_HD Vec3 pcisphPredictPosition(const CollisionParams& C, float dt, Vec3 a, Vec3 x, Vec3 v) {
  integrateParticle(C, dt, a, x, v);
  return x;
}

// The pressure correction from the predicted density; returns the new pressure. With
// solver.warm_start a step begins from the previous step's pressure, else from 0 (the paper).
SPH_HD float pcisphPressure(const PcisphParams& Q, float p_old, float rho_pred) {
  const float p = Q.carry * p_old + Q.delta * (rho_pred - Q.rho0);
  return p > 0.0f ? p : 0.0f;
}

// Relative compression of one particle (0 where the predicted density is below rest).
SPH_HD float pcisphDensityError(const PcisphParams& Q, float rho_pred) {
  const float e = (rho_pred - Q.rho0) * Q.inv_rho0;
  return e > 0.0f ? e : 0.0f;
}

}  // namespace sph
