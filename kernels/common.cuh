// Shared definitions for the host-device math: the SPH_HD qualifier and a small vector type.
// Everything in kernels/*.cuh is header-only, has no static state, and is compiled both by the
// host compiler (CPU backend) and by nvcc (CUDA backend), so a formula exists exactly once.
#pragma once

#include <cstdint>

#if defined(__CUDACC__)
#define SPH_HD __host__ __device__ __forceinline__
#else
#define SPH_HD inline
#endif

#if defined(__CUDACC__)
#include <math.h>
#define SPH_SQRTF sqrtf
#define SPH_POWF powf
#else
#include <cmath>
#define SPH_SQRTF std::sqrt
#define SPH_POWF std::pow
#endif

namespace sph {

struct Vec3 {
  float x, y, z;
};

SPH_HD Vec3 make_vec3(float x, float y, float z) { return Vec3{x, y, z}; }
SPH_HD Vec3 operator+(Vec3 a, Vec3 b) { return Vec3{a.x + b.x, a.y + b.y, a.z + b.z}; }
SPH_HD Vec3 operator-(Vec3 a, Vec3 b) { return Vec3{a.x - b.x, a.y - b.y, a.z - b.z}; }
SPH_HD Vec3 operator*(float s, Vec3 a) { return Vec3{s * a.x, s * a.y, s * a.z}; }
SPH_HD Vec3 operator*(Vec3 a, float s) { return Vec3{s * a.x, s * a.y, s * a.z}; }
SPH_HD Vec3& operator+=(Vec3& a, Vec3 b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
SPH_HD float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
SPH_HD float norm2(Vec3 a) { return dot(a, a); }

// Particle kinds stored with every particle. Boundary particles (Akinci et al. 2012) are static
// and carry their volume-weighted "mass" psi_b instead of a fluid mass.
enum ParticleKind : uint32_t { kFluid = 0, kBoundary = 1 };

// Ghost copies of particles owned by another MPI rank (the halo) carry this bit in `kind`; they
// take part in sums as neighbours only. kind & kKindMask is the base kind (fluid, boundary).
constexpr uint32_t kGhostFlag = 1u << 4;
constexpr uint32_t kKindMask = 0xFu;
SPH_HD uint32_t baseKind(uint32_t kind) { return kind & kKindMask; }
SPH_HD bool isGhost(uint32_t kind) { return (kind & kGhostFlag) != 0; }

// Device status word bits (data-dependent failures found inside kernels).
enum StatusBits : uint32_t {
  kStatusOk = 0,
  kStatusNaN = 1u << 0,        // NaN or infinite position, velocity or density
  kStatusEscaped = 1u << 1,    // particle left the domain
  kStatusDensity = 1u << 2,    // density outside the sane band
  kStatusOverflow = 1u << 3,   // a neighbour/staging capacity was exceeded
};

}  // namespace sph
