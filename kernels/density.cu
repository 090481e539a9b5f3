// Stage 4 (paper 3.3, Figure 4): rho_i = sum_j m_j W(r_ij) over the 27 neighbour blocks (or, with
// sph.density = "continuity", rho_i advanced by its rate, density_rate.cuh), then the wall
// pressure of boundary particles from the fluid just computed.
#include <stdexcept>

#include "cuda_check.cuh"
#include "density.cuh"
#include "density_rate.cuh"
#include "neighbour_staging.cuh"
#include "pair_terms.cuh"

namespace sph {

namespace {

// kWalls: sph.wall_density = "extrapolated" (pair_terms.cuh): wall neighbours summed apart (their
// kinds staged too), then the fluid sum normalised; false is the summation over every neighbour.
template <class Kernel, bool kWalls>
__global__ void fluidDensityKernel(const float4* __restrict__ pos,
                                   const float4* __restrict__ vel, float2* __restrict__ rhop,
                                   DeviceNeighbours nb, PhysicsParams P, Kernel k, int tpp) {
  extern __shared__ float4 s_pos[];  // (x, y, z, m) of the staged particles
  uint32_t* s_wall = reinterpret_cast<uint32_t*>(s_pos + blockDim.x);  // kWalls only
  __shared__ StagedRanges r;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  // tpp threads per particle: lane `sub` sums staged slots sub, sub + tpp, ...
  const uint32_t slot_i = threadIdx.x / tpp;
  const int sub = int(threadIdx.x % tpp);
  const uint32_t i = nb.piece_start[piece] + slot_i;
  const bool active = slot_i < count;
  const bool fluid = active && kindOf(vel[i]) == kFluid;
  if (!__syncthreads_or(fluid)) return;  // walls only: their pass is launchWallPressure
  loadStagedRanges(nb, piece, r);
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) xi = pos[i];
  const float support2 = P.support2;
  float rho = 0.0f;
  WallDensitySums walls;
  forEachStaged(
      r,
      [&](int slot, uint32_t j) {
        s_pos[slot] = pos[j];
        if (kWalls) s_wall[slot] = baseKind(kindOf(vel[j])) != kFluid;
      },
      [&](int m) {
        if (!fluid) return;
        for (int s = sub; s < m; s += tpp) {
          const float4 pj = s_pos[s];
          const float r2 = distance2Rn(xi.x, xi.y, xi.z, pj.x, pj.y, pj.z);
          if (!(r2 < support2)) continue;
          if (kWalls && s_wall[s]) {
            const Vec3 rv{__fsub_rn(xi.x, pj.x), __fsub_rn(xi.y, pj.y), __fsub_rn(xi.z, pj.z)};
            wallDensityTerm(k, P, walls, pj.w, rv, r2);
          } else {
            rho += densityTerm(k, pj.w, r2);
          }
        }
      });
  rho = groupSum(rho, tpp);
  if (kWalls) {
    walls.volume = groupSum(walls.volume, tpp);
    walls.rise = groupSum(walls.rise, tpp);
    rho = extrapolatedWallDensity(rho, walls);
  }
  if (fluid && sub == 0) rhop[i] = make_float2(rho, P.eos.pressure(rho));
}

// The continuity equation: rho_i += dt drho_i/dt over the staged neighbours, with their
// densities of before the pass (rho_prev: the first part of a split pass keeps them for the
// second), then the Tait pressure.
template <class Kernel, DensityRate kRate>
__global__ void fluidContinuityKernel(const float4* __restrict__ pos,
                                      const float4* __restrict__ vel,
                                      const float2* __restrict__ rho_prev,
                                      float2* __restrict__ rhop, DeviceNeighbours nb,
                                      PhysicsParams P, Kernel k, float dt, int tpp) {
  // Staged: (x, y, z, m), (v, kind) and rho.
  extern __shared__ float4 smem[];
  float4* s_pos = smem;
  float4* s_vel = smem + blockDim.x;
  float* s_rho = reinterpret_cast<float*>(s_vel + blockDim.x);
  __shared__ StagedRanges r;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  const uint32_t slot_i = threadIdx.x / tpp;
  const int sub = int(threadIdx.x % tpp);
  const uint32_t i = nb.piece_start[piece] + slot_i;
  const bool active = slot_i < count;
  float4 vi4 = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) vi4 = vel[i];
  const bool fluid = active && kindOf(vi4) == kFluid;
  if (!__syncthreads_or(fluid)) return;
  loadStagedRanges(nb, piece, r);
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  float rho_i = 0.0f;
  if (active) xi = pos[i], rho_i = rho_prev[i].x;
  const Vec3 vi{vi4.x, vi4.y, vi4.z};
  const float support2 = P.support2;
  float d = 0.0f;
  forEachStaged(
      r,
      [&](int slot, uint32_t j) {
        s_pos[slot] = pos[j];
        s_vel[slot] = vel[j];
        s_rho[slot] = rho_prev[j].x;
      },
      [&](int m) {
        if (!fluid) return;
        for (int s = sub; s < m; s += tpp) {
          const float4 pj = s_pos[s];
          const float r2 = distance2Rn(xi.x, xi.y, xi.z, pj.x, pj.y, pj.z);
          if (r2 >= support2) continue;
          const Vec3 rv{__fsub_rn(xi.x, pj.x), __fsub_rn(xi.y, pj.y), __fsub_rn(xi.z, pj.z)};
          const float4 vj4 = s_vel[s];
          const bool fluid_j = baseKind(kindOf(vj4)) == kFluid;
          const Vec3 vj = fluid_j ? Vec3{vj4.x, vj4.y, vj4.z} : Vec3{0.0f, 0.0f, 0.0f};
          d += pairDensityRate<kRate>(P, vi, rho_i, rv, k.gradFactor(r2), vj, pj.w, s_rho[s],
                                      fluid_j);
        }
      });
  d = groupSum(d, tpp);
  if (fluid && sub == 0) {
    const float rho = integrateDensity(rho_i, d, dt);
    rhop[i] = make_float2(rho, P.eos.pressure(rho));
  }
}

template <class Kernel>
__global__ void wallPressureKernel(const float4* __restrict__ pos,
                                   const float4* __restrict__ vel, float2* __restrict__ rhop,
                                   DeviceNeighbours nb, PhysicsParams P, Kernel k, int tpp) {
  // Staged: (x, y, z, m), (rho, p) and whether the particle is fluid.
  extern __shared__ float4 smem[];
  float4* s_pos = smem;
  float2* s_q = reinterpret_cast<float2*>(smem + blockDim.x);
  uint32_t* s_fluid = reinterpret_cast<uint32_t*>(s_q + blockDim.x);
  __shared__ StagedRanges r;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  const uint32_t slot_i = threadIdx.x / tpp;
  const int sub = int(threadIdx.x % tpp);
  const uint32_t i = nb.piece_start[piece] + slot_i;
  const bool active = slot_i < count;
  const bool wall = active && kindOf(vel[i]) == kBoundary;
  if (!__syncthreads_or(wall)) return;
  loadStagedRanges(nb, piece, r);
  float4 xb = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) xb = pos[i];
  WallSums acc;
  forEachStaged(
      r,
      [&](int slot, uint32_t j) {
        const bool f = baseKind(kindOf(vel[j])) == kFluid;
        s_pos[slot] = pos[j];
        s_q[slot] = f ? rhop[j] : make_float2(0.0f, 0.0f);  // walls' rhop is being written
        s_fluid[slot] = f;
      },
      [&](int m) {
        if (!wall) return;
        for (int s = sub; s < m; s += tpp) {
          if (!s_fluid[s]) continue;
          const float4 pj = s_pos[s];
          const Vec3 rv{__fsub_rn(xb.x, pj.x), __fsub_rn(xb.y, pj.y), __fsub_rn(xb.z, pj.z)};
          const float r2 = distance2Rn(xb.x, xb.y, xb.z, pj.x, pj.y, pj.z);
          if (r2 < P.support2) wallPressureTerm(k, P, acc, rv, r2, s_q[s].y, s_q[s].x);
        }
      });
  acc.pw = groupSum(acc.pw, tpp);
  acc.rg = groupSum(acc.rg, tpp);
  acc.w = groupSum(acc.w, tpp);
  if (wall && sub == 0) {
    const float p = wallPressure(P, acc);
    rhop[i] = make_float2(P.eos.density(p), p);
  }
}

template <class Kernel, DensityRate kRate>
void launchContinuity(const DeviceParticles& d, const DeviceNeighbours& nb, uint32_t num_pieces,
                      int threads, const PhysicsParams& phys, Kernel k, cudaStream_t stream,
                      int tpp, const float2* rho_prev, float dt) {
  const std::size_t smem = std::size_t(threads) * (2 * sizeof(float4) + sizeof(float));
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
    const std::size_t smem = std::size_t(threads) * (sizeof(float4) + sizeof(uint32_t));
    fluidDensityKernel<Kernel, true>
        <<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, d.rhop, nb, phys, k, tpp);
  } else if (!wall_pass) {
    const std::size_t smem = std::size_t(threads) * sizeof(float4);
    fluidDensityKernel<Kernel, false>
        <<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, d.rhop, nb, phys, k, tpp);
  } else {
    const std::size_t smem =
        std::size_t(threads) * (sizeof(float4) + sizeof(float2) + sizeof(uint32_t));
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
