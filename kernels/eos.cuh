// Equations of state.
#pragma once

#include "common.cuh"

namespace sph {

// Tait equation (Becker & Teschner 2007): p = B ((rho / rho0)^gamma - 1), B = rho0 c0^2 / gamma.
struct TaitEos {
  float rho0, inv_rho0, B;
  int gamma;
  bool clamp_negative;  // free surfaces: summation density is deficient there, p < 0 would glue
  static TaitEos make(float rho0, float c0, int gamma, bool clamp) {
    return TaitEos{rho0, 1.0f / rho0, rho0 * c0 * c0 / float(gamma), gamma, clamp};
  }
  SPH_HD float pressure(float rho) const {
    const float x = rho * inv_rho0;
    float xg;
    if (gamma == 7) {
      const float x2 = x * x, x4 = x2 * x2;
      xg = x4 * x2 * x;
    } else {
      xg = SPH_POWF(x, float(gamma));
    }
    const float p = B * (xg - 1.0f);
    return (clamp_negative && p < 0.0f) ? 0.0f : p;
  }
  // Inverse: the density at which the (unclamped) equation gives pressure p.
  SPH_HD float density(float p) const {
    const float x = p / B + 1.0f;
    return x > 0.0f ? rho0 * SPH_POWF(x, 1.0f / float(gamma)) : 0.0f;
  }
};

}  // namespace sph
