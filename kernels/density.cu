// Stage 4 (paper 3.3, Figure 4): rho_i = sum_j m_j W(r_ij) over the 27 neighbour blocks (or, with
// sph.density = "continuity", rho_i advanced by its rate, density_rate.cuh), then the wall
// pressure of boundary particles from the fluid just computed.
#include <stdexcept>
#include <type_traits>

#include "cuda_check.cuh"
#include "density.cuh"
#include "density_rate.cuh"
#include "pair_terms.cuh"
#include "traversal.cuh"

namespace sph {

namespace {

// kWalls: sph.wall_density = "extrapolated" (pair_terms.cuh): wall neighbours summed apart (their
// kinds staged too), then the fluid sum normalised; false is the summation over every neighbour.
template <class Kernel, bool kWalls>
struct FluidDensity : PairEvaluator {
  // Staged: (x, y, z, m) and, with kWalls, whether the particle is a wall.
  using Slots = std::conditional_t<kWalls, StagedSlots<uint32_t>, StagedSlots<>>;
  const float4* __restrict__ positions;
  const float4* __restrict__ vel;
  float2* __restrict__ rhop;
  const PhysicsParams& P;
  const Kernel& k;
  uint32_t* s_wall = nullptr;  // kWalls only
  float rho = 0.0f;
  WallDensitySums walls;

  __device__ FluidDensity(const float4* pos, const float4* v, float2* rp, const PhysicsParams& p,
                          const Kernel& kk)
      : positions(pos), vel(v), rhop(rp), P(p), k(kk) {
    if constexpr (kWalls) s_wall = Slots::template array<0>();
  }
  // A piece of walls only has no work: their pass is launchWallPressure.
  __device__ __forceinline__ bool isSelf(const PieceThread& t) const {
    return t.active && kindOf(vel[t.i]) == kFluid;
  }
  __device__ __forceinline__ void loadSelf(const PieceThread&, float4) {}
  __device__ __forceinline__ void stage(int slot, uint32_t j) {
    if constexpr (kWalls) s_wall[slot] = baseKind(kindOf(vel[j])) != kFluid;
  }
  __device__ __forceinline__ void pair(const StagedPair& p) {
    const float r2 = p.r2();
    if (!(r2 < P.support2)) return;
    if (kWalls && s_wall[p.s])
      wallDensityTerm(k, P, walls, p.xj.w, p.r(), r2);
    else
      rho += densityTerm(k, p.xj.w, r2);
  }
  __device__ __forceinline__ void reduce(int tpp) {
    rho = groupSum(rho, tpp);
    if (kWalls) {
      walls.volume = groupSum(walls.volume, tpp);
      walls.rise = groupSum(walls.rise, tpp);
      rho = extrapolatedWallDensity(rho, walls);
    }
  }
  __device__ __forceinline__ void finish(const PieceThread& t, bool fluid) {
    if (fluid && t.sub == 0) rhop[t.i] = make_float2(rho, P.eos.pressure(rho));
  }
};

template <class Kernel, bool kWalls>
__global__ void fluidDensityKernel(const float4* __restrict__ pos,
                                   const float4* __restrict__ vel, float2* __restrict__ rhop,
                                   DeviceNeighbours nb, PhysicsParams P, Kernel k, int tpp) {
  FluidDensity<Kernel, kWalls> ev(pos, vel, rhop, P, k);
  traversePiece(nb, ev, tpp);
}

// The continuity equation: rho_i += dt drho_i/dt over the staged neighbours, with their
// densities of before the pass (rho_prev: the first part of a split pass keeps them for the
// second), then the Tait pressure.
template <class Kernel, DensityRate kRate>
struct FluidContinuity : PairEvaluator {
  using Slots = StagedSlots<float4, float>;  // staged: (x, y, z, m), (v, kind) and rho
  const float4* __restrict__ positions;
  const float4* __restrict__ vel;
  const float2* __restrict__ rho_prev;
  float2* __restrict__ rhop;
  const PhysicsParams& P;
  const Kernel& k;
  float dt;
  float4* s_vel = Slots::template array<0>();
  float* s_rho = Slots::template array<1>();
  float4 vi4 = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  Vec3 vi;
  float rho_i = 0.0f;
  float d = 0.0f;

  __device__ FluidContinuity(const float4* pos, const float4* v, const float2* rp0, float2* rp,
                             const PhysicsParams& p, const Kernel& kk, float step)
      : positions(pos), vel(v), rho_prev(rp0), rhop(rp), P(p), k(kk), dt(step) {}
  __device__ __forceinline__ bool isSelf(const PieceThread& t) {
    if (t.active) vi4 = vel[t.i];
    return t.active && kindOf(vi4) == kFluid;
  }
  __device__ __forceinline__ void loadSelf(const PieceThread& t, float4) {
    if (t.active) rho_i = rho_prev[t.i].x;
    vi = Vec3{vi4.x, vi4.y, vi4.z};
  }
  __device__ __forceinline__ void stage(int slot, uint32_t j) {
    s_vel[slot] = vel[j];
    s_rho[slot] = rho_prev[j].x;
  }
  __device__ __forceinline__ void pair(const StagedPair& p) {
    const float r2 = p.r2();
    if (r2 >= P.support2) return;
    const Vec3 rv = p.r();
    const float4 vj4 = s_vel[p.s];
    const bool fluid_j = baseKind(kindOf(vj4)) == kFluid;
    const Vec3 vj = fluid_j ? Vec3{vj4.x, vj4.y, vj4.z} : Vec3{0.0f, 0.0f, 0.0f};
    d += pairDensityRate<kRate>(P, vi, rho_i, rv, k.gradFactor(r2), vj, p.xj.w, s_rho[p.s],
                                fluid_j);
  }
  __device__ __forceinline__ void reduce(int tpp) { d = groupSum(d, tpp); }
  __device__ __forceinline__ void finish(const PieceThread& t, bool fluid) {
    if (fluid && t.sub == 0) {
      const float rho = integrateDensity(rho_i, d, dt);
      rhop[t.i] = make_float2(rho, P.eos.pressure(rho));
    }
  }
};

template <class Kernel, DensityRate kRate>
__global__ void fluidContinuityKernel(const float4* __restrict__ pos,
                                      const float4* __restrict__ vel,
                                      const float2* __restrict__ rho_prev,
                                      float2* __restrict__ rhop, DeviceNeighbours nb,
                                      PhysicsParams P, Kernel k, float dt, int tpp) {
  FluidContinuity<Kernel, kRate> ev(pos, vel, rho_prev, rhop, P, k, dt);
  traversePiece(nb, ev, tpp);
}

// The wall pressure of boundary particles from their fluid neighbours (after the fluid pass).
template <class Kernel>
struct WallPressure : PairEvaluator {
  // Staged: (x, y, z, m), (rho, p) and whether the particle is fluid.
  using Slots = StagedSlots<float2, uint32_t>;
  const float4* __restrict__ positions;
  const float4* __restrict__ vel;
  float2* __restrict__ rhop;
  const PhysicsParams& P;
  const Kernel& k;
  float2* s_q = Slots::template array<0>();
  uint32_t* s_fluid = Slots::template array<1>();
  WallSums acc;

  __device__ WallPressure(const float4* pos, const float4* v, float2* rp, const PhysicsParams& p,
                          const Kernel& kk)
      : positions(pos), vel(v), rhop(rp), P(p), k(kk) {}
  __device__ __forceinline__ bool isSelf(const PieceThread& t) const {
    return t.active && kindOf(vel[t.i]) == kBoundary;
  }
  __device__ __forceinline__ void loadSelf(const PieceThread&, float4) {}
  __device__ __forceinline__ void stage(int slot, uint32_t j) {
    const bool f = baseKind(kindOf(vel[j])) == kFluid;
    s_q[slot] = f ? rhop[j] : make_float2(0.0f, 0.0f);  // walls' rhop is being written
    s_fluid[slot] = f;
  }
  __device__ __forceinline__ bool candidate(int s) const { return s_fluid[s]; }
  __device__ __forceinline__ void pair(const StagedPair& p) {
    const Vec3 rv = p.r();
    const float r2 = p.r2();
    if (r2 < P.support2) wallPressureTerm(k, P, acc, rv, r2, s_q[p.s].y, s_q[p.s].x);
  }
  __device__ __forceinline__ void reduce(int tpp) {
    acc.pw = groupSum(acc.pw, tpp);
    acc.rg = groupSum(acc.rg, tpp);
    acc.w = groupSum(acc.w, tpp);
  }
  __device__ __forceinline__ void finish(const PieceThread& t, bool wall) {
    if (wall && t.sub == 0) {
      const float p = wallPressure(P, acc);
      rhop[t.i] = make_float2(P.eos.density(p), p);
    }
  }
};

template <class Kernel>
__global__ void wallPressureKernel(const float4* __restrict__ pos,
                                   const float4* __restrict__ vel, float2* __restrict__ rhop,
                                   DeviceNeighbours nb, PhysicsParams P, Kernel k, int tpp) {
  WallPressure<Kernel> ev(pos, vel, rhop, P, k);
  traversePiece(nb, ev, tpp);
}

template <class Kernel, DensityRate kRate>
void launchContinuity(const DeviceParticles& d, const DeviceNeighbours& nb, uint32_t num_pieces,
                      int threads, const PhysicsParams& phys, Kernel k, cudaStream_t stream,
                      int tpp, const float2* rho_prev, float dt) {
  const std::size_t smem = stagedBytes<FluidContinuity<Kernel, kRate>>(threads);
  fluidContinuityKernel<Kernel, kRate><<<num_pieces, threads, smem, stream>>>(
      d.pos, d.vel, rho_prev, d.rhop, nb, phys, k, dt, tpp);
}

template <class Kernel>
void launchPasses(bool wall_pass, const DeviceParticles& d, const DeviceNeighbours& nb,
                  uint32_t num_pieces, int threads, const PhysicsParams& phys, Kernel k,
                  cudaStream_t stream, int tpp, const float2* rho_prev, float dt) {
  if (!wall_pass && continuityDensity(phys.density_rate)) {
    if (!rho_prev)
      throw std::logic_error("launchFluidDensity: the continuity density needs rho_prev");
    if (phys.density_rate == DensityRate::kMolteni)
      launchContinuity<Kernel, DensityRate::kMolteni>(d, nb, num_pieces, threads, phys, k, stream,
                                                      tpp, rho_prev, dt);
    else if (phys.density_rate == DensityRate::kFourtakas)
      launchContinuity<Kernel, DensityRate::kFourtakas>(d, nb, num_pieces, threads, phys, k,
                                                        stream, tpp, rho_prev, dt);
    else
      launchContinuity<Kernel, DensityRate::kContinuity>(d, nb, num_pieces, threads, phys, k,
                                                         stream, tpp, rho_prev, dt);
  } else if (!wall_pass && phys.wall_density == WallDensity::kExtrapolated) {
    const std::size_t smem = stagedBytes<FluidDensity<Kernel, true>>(threads);
    fluidDensityKernel<Kernel, true>
        <<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, d.rhop, nb, phys, k, tpp);
  } else if (!wall_pass) {
    const std::size_t smem = stagedBytes<FluidDensity<Kernel, false>>(threads);
    fluidDensityKernel<Kernel, false>
        <<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, d.rhop, nb, phys, k, tpp);
  } else {
    const std::size_t smem = stagedBytes<WallPressure<Kernel>>(threads);
    wallPressureKernel<Kernel>
        <<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, d.rhop, nb, phys, k, tpp);
  }
  CUDA_CHECK_LAUNCH();
}

void launchPass(bool wall_pass, const DeviceParticles& d, const DeviceNeighbours& nb,
                uint32_t num_pieces, int threads, const PhysicsParams& phys,
                cudaStream_t stream, int tpp, const float2* rho_prev = nullptr, float dt = 0.0f) {
  if (num_pieces == 0) return;
  if (phys.kernel == KernelType::kWendlandC2)
    launchPasses(wall_pass, d, nb, num_pieces, threads, phys, WendlandC2::make(phys.h), stream,
                 tpp, rho_prev, dt);
  else
    launchPasses(wall_pass, d, nb, num_pieces, threads, phys, CubicSpline::make(phys.h), stream,
                 tpp, rho_prev, dt);
}

}  // namespace

void launchFluidDensity(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        cudaStream_t stream, int tpp, const float2* rho_prev, float dt) {
  launchPass(false, d, nb, num_pieces, threads, phys, stream, tpp, rho_prev, dt);
}

void launchWallPressure(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        cudaStream_t stream, int tpp) {
  launchPass(true, d, nb, num_pieces, threads, phys, stream, tpp);
}

}  // namespace sph
