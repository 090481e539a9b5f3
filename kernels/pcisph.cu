// PCISPH stages (Solenthaler & Pajarola 2009) on the GPU, with the math of pcisph.cuh and
// pair_terms.cuh shared with the CPU backend. The pair passes stage neighbours through shared
// memory exactly like density.cu and forces.cu, so each thread's sums run in the CPU's order.
#include "cuda_check.cuh"
#include "neighbour_staging.cuh"
#include "pair_terms.cuh"
#include "pcisph_launch.cuh"

namespace sph {

namespace {

// kPressure = false: gravity + viscosity (kept in anp); true: anp + pressure with rest density.
template <class Kernel, bool kPressure, bool kVisc>
__global__ void pcisphForcesKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                                   const float2* __restrict__ rhop, float4* __restrict__ acc,
                                   float4* __restrict__ anp, DeviceNeighbours nb, PhysicsParams P,
                                   Kernel k, DeviceScalars* __restrict__ scalars, int tpp) {
  extern __shared__ float4 smem[];
  float4* s_pos = smem;
  float4* s_vel = smem + blockDim.x;
  float2* s_rp = reinterpret_cast<float2*>(smem + 2 * blockDim.x);
  __shared__ StagedRanges r;
  __shared__ uint32_t s_vmax2, s_amax2;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  const uint32_t slot_i = threadIdx.x / tpp;
  const int sub = int(threadIdx.x % tpp);
  const uint32_t i = nb.piece_start[piece] + slot_i;
  const bool active = slot_i < count;
  float4 vi4 = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) vi4 = vel[i];
  const bool fluid = active && kindOf(vi4) == kFluid;
  const float4 zero = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (!__syncthreads_or(fluid)) {
    if (active && sub == 0) {
      acc[i] = zero;
      if (!kPressure) anp[i] = zero;
    }
    return;
  }
  if (threadIdx.x == 0) s_vmax2 = s_amax2 = 0u;
  loadStagedRanges(nb, piece, r);

  const float inv_rho0 = P.eos.inv_rho0;
  ForceSelf self{Vec3{0, 0, 0}, Vec3{0, 0, 0}, 1.0f, 1.0f, 0.0f};
  Vec3 base = P.gravity;
  if (active) {
    const float4 xi = pos[i];
    const float2 q = rhop[i];
    self.x = Vec3{xi.x, xi.y, xi.z};
    self.v = Vec3{vi4.x, vi4.y, vi4.z};
    self.rho = kPressure ? P.eos.rho0 : q.x;
    self.inv_rho = kPressure ? inv_rho0 : 1.0f / q.x;
    self.p = q.y;
    if (kPressure) {
      const float4 b = anp[i];
      base = Vec3{b.x, b.y, b.z};
    }
  }
  Vec3 a{0.0f, 0.0f, 0.0f};
  if (kPressure || kVisc) {
    forEachStaged(
        r,
        [&](int slot, uint32_t j) {
          s_pos[slot] = pos[j];
          s_vel[slot] = vel[j];
          const float2 q = rhop[j];
          const bool bnd = baseKind(kindOf(vel[j])) != kFluid;
          // Walls carry the rest density; the pressure pass uses rho0 throughout.
          s_rp[slot] = make_float2(kPressure || bnd ? inv_rho0 : 1.0f / q.x, q.y);
        },
        [&](int m) {
          if (!fluid) return;
          for (int s = sub; s < m; s += tpp) {
            const float4 pj = s_pos[s];
            const float4 vj = s_vel[s];
            const float2 q = s_rp[s];
            const bool bnd = baseKind(kindOf(vj)) != kFluid;
            const Vec3 v_j = bnd ? Vec3{0.0f, 0.0f, 0.0f} : Vec3{vj.x, vj.y, vj.z};
            a += pairAccelerationT<Kernel, kPressure, kVisc>(k, P, self, Vec3{pj.x, pj.y, pj.z},
                                                             v_j, pj.w, q.x, q.y);
          }
        });
  }
  a = base + Vec3{groupSum(a.x, tpp), groupSum(a.y, tpp), groupSum(a.z, tpp)};
  if (active && sub == 0) {
    const float4 out = fluid ? make_float4(a.x, a.y, a.z, 0.0f) : zero;
    acc[i] = out;
    if (!kPressure) anp[i] = out;
    if (fluid) {
      const float v2 = norm2(self.v), a2 = norm2(a);
      if (v2 >= 0.0f) atomicMax(&s_vmax2, __float_as_uint(v2));
      if (a2 >= 0.0f) atomicMax(&s_amax2, __float_as_uint(a2));
    }
  }
  __syncthreads();
  if (threadIdx.x == 0) {
    if (s_vmax2) atomicMax(&scalars->vmax2, s_vmax2);
    if (s_amax2) atomicMax(&scalars->amax2, s_amax2);
  }
}

__global__ void predictKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                              const float4* __restrict__ acc, float4* __restrict__ xstar,
                              uint32_t n, float dt, PhysicsParams P) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const float4 x4 = pos[i], v4 = vel[i];
  Vec3 x{x4.x, x4.y, x4.z};
  if (kindOf(v4) == kFluid) {
    const float4 a4 = acc[i];
    x = pcisphPredictPosition(P.walls, dt, Vec3{a4.x, a4.y, a4.z}, x, Vec3{v4.x, v4.y, v4.z});
  }
  xstar[i] = make_float4(x.x, x.y, x.z, x4.w);
}

template <class Kernel>
__global__ void predictedDensityKernel(const float4* __restrict__ xstar,
                                       const float4* __restrict__ vel, float2* __restrict__ rhop,
                                       DeviceNeighbours nb, PhysicsParams P, PcisphParams Q,
                                       Kernel k, DeviceScalars* __restrict__ scalars, int tpp) {
  extern __shared__ float4 s_pos[];  // (x*, y*, z*, m) of the staged particles
  __shared__ StagedRanges r;
  __shared__ uint32_t s_err;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  const uint32_t slot_i = threadIdx.x / tpp;
  const int sub = int(threadIdx.x % tpp);
  const uint32_t i = nb.piece_start[piece] + slot_i;
  const bool active = slot_i < count;
  const bool fluid = active && kindOf(vel[i]) == kFluid;
  if (!__syncthreads_or(fluid)) return;
  if (threadIdx.x == 0) s_err = 0u;
  loadStagedRanges(nb, piece, r);
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) xi = xstar[i];
  const float support2 = P.support2;
  float rho = 0.0f;
  forEachStaged(
      r, [&](int slot, uint32_t j) { s_pos[slot] = xstar[j]; },
      [&](int m) {
        if (!fluid) return;
        for (int s = sub; s < m; s += tpp) {
          const float4 pj = s_pos[s];
          const float r2 = distance2Rn(xi.x, xi.y, xi.z, pj.x, pj.y, pj.z);
          if (r2 < support2) rho += densityTerm(k, pj.w, r2);
        }
      });
  rho = groupSum(rho, tpp);
  if (fluid && sub == 0) {
    rhop[i] = make_float2(rho, pcisphPressure(Q, rhop[i].y, rho));
    const float e = pcisphDensityError(Q, rho);
    if (e > 0.0f) atomicMax(&s_err, __float_as_uint(e));
  }
  __syncthreads();
  if (threadIdx.x == 0 && s_err) atomicMax(&scalars->rho_err, s_err);
}

template <bool kPressure, class Kernel>
void launchForcesPass(const DeviceParticles& d, float4* acc, float4* anp,
                      const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                      const PhysicsParams& phys, Kernel k, DeviceScalars* scalars,
                      cudaStream_t stream, int tpp) {
  const std::size_t smem = std::size_t(threads) * (2 * sizeof(float4) + sizeof(float2));
  if (!kPressure && viscosityOn(phys))
    pcisphForcesKernel<Kernel, kPressure, true><<<num_pieces, threads, smem, stream>>>(
        d.pos, d.vel, d.rhop, acc, anp, nb, phys, k, scalars, tpp);
  else
    pcisphForcesKernel<Kernel, kPressure, false><<<num_pieces, threads, smem, stream>>>(
        d.pos, d.vel, d.rhop, acc, anp, nb, phys, k, scalars, tpp);
  CUDA_CHECK_LAUNCH();
}

template <bool kPressure>
void forcesPass(const DeviceParticles& d, float4* acc, float4* anp, const DeviceNeighbours& nb,
                uint32_t num_pieces, int threads, const PhysicsParams& phys,
                DeviceScalars* scalars, cudaStream_t stream, int tpp) {
  if (num_pieces == 0) return;
  if (phys.kernel == KernelType::kWendlandC2)
    launchForcesPass<kPressure>(d, acc, anp, nb, num_pieces, threads, phys,
                                WendlandC2::make(phys.h), scalars, stream, tpp);
  else
    launchForcesPass<kPressure>(d, acc, anp, nb, num_pieces, threads, phys,
                                CubicSpline::make(phys.h), scalars, stream, tpp);
}

}  // namespace

void launchNonPressureForces(const DeviceParticles& d, float4* acc, float4* anp,
                             const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                             const PhysicsParams& phys, DeviceScalars* scalars,
                             cudaStream_t stream, int tpp) {
  forcesPass<false>(d, acc, anp, nb, num_pieces, threads, phys, scalars, stream, tpp);
}

void launchPressureForces(const DeviceParticles& d, float4* acc, const float4* anp,
                          const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                          const PhysicsParams& phys, DeviceScalars* scalars, cudaStream_t stream,
                          int tpp) {
  // The pressure pass only reads anp.
  forcesPass<true>(d, acc, const_cast<float4*>(anp), nb, num_pieces, threads, phys, scalars,
                   stream, tpp);
}

void launchPredict(const DeviceParticles& d, const float4* acc, float4* xstar, uint32_t n,
                   float dt, const PhysicsParams& phys, cudaStream_t stream) {
  if (n == 0) return;
  const int threads = 256;
  predictKernel<<<(n + threads - 1) / threads, threads, 0, stream>>>(d.pos, d.vel, acc, xstar, n,
                                                                     dt, phys);
  CUDA_CHECK_LAUNCH();
}

void launchPredictedDensity(const DeviceParticles& d, const float4* xstar,
                            const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                            const PhysicsParams& phys, const PcisphParams& q,
                            DeviceScalars* scalars, cudaStream_t stream, int tpp) {
  if (num_pieces == 0) return;
  const std::size_t smem = std::size_t(threads) * sizeof(float4);
  if (phys.kernel == KernelType::kWendlandC2)
    predictedDensityKernel<WendlandC2><<<num_pieces, threads, smem, stream>>>(
        xstar, d.vel, d.rhop, nb, phys, q, WendlandC2::make(phys.h), scalars, tpp);
  else
    predictedDensityKernel<CubicSpline><<<num_pieces, threads, smem, stream>>>(
        xstar, d.vel, d.rhop, nb, phys, q, CubicSpline::make(phys.h), scalars, tpp);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
