// Smoothing kernels with compact support radius R = 2h. Each kernel is a small POD built from h;
// the hot loops take it as a template parameter so the choice costs nothing at run time.
#pragma once

#include "common.cuh"

namespace sph {

constexpr float kPi = 3.14159265358979323846f;

// Cubic B-spline (Monaghan 1992), sigma = 1 / (pi h^3) in 3D.
struct CubicSpline {
  float h, inv_h, sigma;
  static CubicSpline make(float h_) { return CubicSpline{h_, 1.0f / h_, 1.0f / (kPi * h_ * h_ * h_)}; }
  // W(r) from r^2 (0 outside the support).
  SPH_HD float W(float r2) const {
    const float q = SPH_SQRTF(r2) * inv_h;
    if (q < 1.0f) return sigma * (1.0f - 1.5f * q * q + 0.75f * q * q * q);
    if (q < 2.0f) {
      const float t = 2.0f - q;
      return sigma * 0.25f * t * t * t;
    }
    return 0.0f;
  }
  // (dW/dr) / r, so that grad W = gradFactor * (r_i - r_j). Finite at r = 0 (returns the limit).
  SPH_HD float gradFactor(float r2) const {
    const float r = SPH_SQRTF(r2);
    const float q = r * inv_h;
    const float s = sigma * inv_h * inv_h;  // dW/dr = sigma/h * f'(q), divided by r = q h
    if (q < 1.0f) return s * (-3.0f + 2.25f * q);
    if (q < 2.0f) {
      const float t = 2.0f - q;
      return s * (-0.75f * t * t) / q;
    }
    return 0.0f;
  }
};

// Wendland C2 (Wendland 1995; Dehnen & Aly 2012 normalisation), support 2h:
// W = 21 / (16 pi h^3) (1 - q/2)^4 (2q + 1).
struct WendlandC2 {
  float h, inv_h, sigma;
  static WendlandC2 make(float h_) {
    return WendlandC2{h_, 1.0f / h_, 21.0f / (16.0f * kPi * h_ * h_ * h_)};
  }
  SPH_HD float W(float r2) const {
    const float q = SPH_SQRTF(r2) * inv_h;
    if (q >= 2.0f) return 0.0f;
    const float t = 1.0f - 0.5f * q;
    const float t2 = t * t;
    return sigma * t2 * t2 * (2.0f * q + 1.0f);
  }
  // dW/dq = -5 q (1 - q/2)^3, so (dW/dr)/r = sigma/h^2 * (-5) (1 - q/2)^3.
  SPH_HD float gradFactor(float r2) const {
    const float q = SPH_SQRTF(r2) * inv_h;
    if (q >= 2.0f) return 0.0f;
    const float t = 1.0f - 0.5f * q;
    return sigma * inv_h * inv_h * (-5.0f) * t * t * t;
  }
};

enum class KernelType : int { kCubicSpline = 0, kWendlandC2 = 1 };

}  // namespace sph
