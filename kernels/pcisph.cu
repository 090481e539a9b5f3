// PCISPH stages (Solenthaler & Pajarola 2009) on the GPU, with the math of pcisph.cuh and
// pair_terms.cuh shared with the CPU backend. The pair passes are evaluators of traversal.cuh,
// as those of density.cu and forces.cu, so each thread's sums run in the CPU's order.
#include "cuda_check.cuh"
#include "pair_terms.cuh"
#include "pcisph_launch.cuh"
#include "traversal.cuh"

namespace sph {

namespace {

// kPressure = false: gravity + viscosity (kept in anp); true: anp + pressure with rest density.
template <class Kernel, bool kPressure, bool kVisc>
struct PcisphForces : PairEvaluator {
  using Slots = StagedSlots<float4, float2>;  // (v, kind), (1/rho, p)
  static constexpr bool kPairs = kPressure || kVisc;  // else gravity only
  const float4* __restrict__ positions;
  const float4* __restrict__ vel;
  const float2* __restrict__ rhop;
  float4* __restrict__ acc;
  float4* __restrict__ anp;
  const PhysicsParams& P;
  const Kernel& k;
  MotionMaxima maxima;  // block maxima of |v|^2 and |a|^2 (forces.cuh)
  float4* s_vel = Slots::template array<0>();
  float2* s_rp = Slots::template array<1>();
  float inv_rho0;
  float4 vi4 = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  ForceSelf self{Vec3{0, 0, 0}, Vec3{0, 0, 0}, 1.0f, 1.0f, 0.0f};
  Vec3 base;
  Vec3 a{0.0f, 0.0f, 0.0f};

  __device__ PcisphForces(const float4* pos, const float4* v, const float2* rp, float4* ac,
                          float4* np, const PhysicsParams& p, const Kernel& kk, DeviceScalars* sc,
                          uint32_t* max2)
      : positions(pos), vel(v), rhop(rp), acc(ac), anp(np), P(p), k(kk), maxima{max2, sc},
        inv_rho0(p.eos.inv_rho0), base(p.gravity) {}
  __device__ __forceinline__ bool isSelf(const PieceThread& t) {
    if (t.active) vi4 = vel[t.i];
    return t.active && kindOf(vi4) == kFluid;
  }
  __device__ __forceinline__ void noSelf(const PieceThread& t) {
    if (t.active && t.sub == 0) {
      const float4 zero = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
      acc[t.i] = zero;
      if (!kPressure) anp[t.i] = zero;
    }
  }
  __device__ __forceinline__ void begin() {
    maxima.reset();
  }
  __device__ __forceinline__ void loadSelf(const PieceThread& t, float4 xi) {
    if (t.active) {
      const float2 q = rhop[t.i];
      self.x = Vec3{xi.x, xi.y, xi.z};
      self.v = Vec3{vi4.x, vi4.y, vi4.z};
      self.rho = kPressure ? P.eos.rho0 : q.x;
      self.inv_rho = kPressure ? inv_rho0 : 1.0f / q.x;
      self.p = q.y;
      if (kPressure) {
        const float4 b = anp[t.i];
        base = Vec3{b.x, b.y, b.z};
      }
    }
  }
  __device__ __forceinline__ void stage(int slot, uint32_t j) {
    s_vel[slot] = vel[j];
    const float2 q = rhop[j];
    const bool bnd = baseKind(kindOf(vel[j])) != kFluid;
    // Walls carry the rest density; the pressure pass uses rho0 throughout.
    s_rp[slot] = make_float2(kPressure || bnd ? inv_rho0 : 1.0f / q.x, q.y);
  }
  // pairAccelerationT tests the support itself, with its own r2 (as the CPU backend's PCISPH).
  __device__ __forceinline__ void pair(const StagedPair& p) {
    const float4 pj = p.xj;
    const float4 vj = s_vel[p.s];
    const float2 q = s_rp[p.s];
    const bool bnd = baseKind(kindOf(vj)) != kFluid;
    const Vec3 v_j = bnd ? Vec3{0.0f, 0.0f, 0.0f} : Vec3{vj.x, vj.y, vj.z};
    a += pairAccelerationT<Kernel, kPressure, kVisc>(k, P, self, Vec3{pj.x, pj.y, pj.z}, v_j,
                                                     pj.w, q.x, q.y);
  }
  __device__ __forceinline__ void reduce(int tpp) {
    a = base + Vec3{groupSum(a.x, tpp), groupSum(a.y, tpp), groupSum(a.z, tpp)};
  }
  __device__ __forceinline__ void finish(const PieceThread& t, bool fluid) {
    if (t.active && t.sub == 0) {
      const float4 out =
          fluid ? make_float4(a.x, a.y, a.z, 0.0f) : make_float4(0.0f, 0.0f, 0.0f, 0.0f);
      acc[t.i] = out;
      if (!kPressure) anp[t.i] = out;
      if (fluid) maxima.add(norm2(self.v), norm2(a));
    }
    maxima.flush();
  }
};

template <class Kernel, bool kPressure, bool kVisc>
__global__ void pcisphForcesKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                                   const float2* __restrict__ rhop, float4* __restrict__ acc,
                                   float4* __restrict__ anp, DeviceNeighbours nb, PhysicsParams P,
                                   Kernel k, DeviceScalars* __restrict__ scalars, int tpp) {
  __shared__ uint32_t s_max2[2];
  PcisphForces<Kernel, kPressure, kVisc> ev(pos, vel, rhop, acc, anp, P, k, scalars, s_max2);
  traversePiece(nb, ev, tpp);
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

// rho* = sum_j m_j W(r*_ij) at the predicted positions, then the pressure correction.
template <class Kernel>
struct PredictedDensity : PairEvaluator {
  using Slots = StagedSlots<>;  // (x*, y*, z*, m) only
  const float4* __restrict__ positions;  // x*
  const float4* __restrict__ vel;
  float2* __restrict__ rhop;
  const PhysicsParams& P;
  const PcisphParams& Q;
  const Kernel& k;
  DeviceScalars* __restrict__ scalars;
  uint32_t* s_err;  // block maximum of the compression (shared)
  float rho = 0.0f;

  __device__ PredictedDensity(const float4* xstar, const float4* v, float2* rp,
                              const PhysicsParams& p, const PcisphParams& q, const Kernel& kk,
                              DeviceScalars* sc, uint32_t* err)
      : positions(xstar), vel(v), rhop(rp), P(p), Q(q), k(kk), scalars(sc), s_err(err) {}
  __device__ __forceinline__ bool isSelf(const PieceThread& t) const {
    return t.active && kindOf(vel[t.i]) == kFluid;
  }
  __device__ __forceinline__ void begin() {
    if (threadIdx.x == 0) *s_err = 0u;
  }
  __device__ __forceinline__ void loadSelf(const PieceThread&, float4) {}
  __device__ __forceinline__ void stage(int, uint32_t) {}
  __device__ __forceinline__ void pair(const StagedPair& p) {
    const float r2 = p.r2();
    if (r2 < P.support2) rho += densityTerm(k, p.xj.w, r2);
  }
  __device__ __forceinline__ void reduce(int tpp) { rho = groupSum(rho, tpp); }
  __device__ __forceinline__ void finish(const PieceThread& t, bool fluid) {
    if (fluid && t.sub == 0) {
      rhop[t.i] = make_float2(rho, pcisphPressure(Q, rhop[t.i].y, rho));
      const float e = pcisphDensityError(Q, rho);
      if (e > 0.0f) atomicMax(s_err, __float_as_uint(e));
    }
    __syncthreads();
    if (threadIdx.x == 0 && *s_err) atomicMax(&scalars->rho_err, *s_err);
  }
};

template <class Kernel>
__global__ void predictedDensityKernel(const float4* __restrict__ xstar,
                                       const float4* __restrict__ vel, float2* __restrict__ rhop,
                                       DeviceNeighbours nb, PhysicsParams P, PcisphParams Q,
                                       Kernel k, DeviceScalars* __restrict__ scalars, int tpp) {
  __shared__ uint32_t s_err;
  PredictedDensity<Kernel> ev(xstar, vel, rhop, P, Q, k, scalars, &s_err);
  traversePiece(nb, ev, tpp);
}

template <bool kPressure, class Kernel>
void launchForcesPass(const DeviceParticles& d, float4* acc, float4* anp,
                      const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                      const PhysicsParams& phys, Kernel k, DeviceScalars* scalars,
                      cudaStream_t stream, int tpp) {
  if (!kPressure && viscosityOn(phys))
    pcisphForcesKernel<Kernel, kPressure, true>
        <<<num_pieces, threads, stagedBytes<PcisphForces<Kernel, kPressure, true>>(threads),
           stream>>>(d.pos, d.vel, d.rhop, acc, anp, nb, phys, k, scalars, tpp);
  else
    pcisphForcesKernel<Kernel, kPressure, false>
        <<<num_pieces, threads, stagedBytes<PcisphForces<Kernel, kPressure, false>>(threads),
           stream>>>(d.pos, d.vel, d.rhop, acc, anp, nb, phys, k, scalars, tpp);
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
  if (phys.kernel == KernelType::kWendlandC2)
    predictedDensityKernel<WendlandC2>
        <<<num_pieces, threads, stagedBytes<PredictedDensity<WendlandC2>>(threads), stream>>>(
            xstar, d.vel, d.rhop, nb, phys, q, WendlandC2::make(phys.h), scalars, tpp);
  else
    predictedDensityKernel<CubicSpline>
        <<<num_pieces, threads, stagedBytes<PredictedDensity<CubicSpline>>(threads), stream>>>(
            xstar, d.vel, d.rhop, nb, phys, q, CubicSpline::make(phys.h), scalars, tpp);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
