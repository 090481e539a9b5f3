// Stages 5-6 (paper 3.3, Figure 4): pressure + viscosity + gravity, then time integration.
#include "cuda_check.cuh"
#include "forces.cuh"
#include "pair_terms.cuh"
#include "shifting.cuh"
#include "traversal.cuh"

namespace sph {

namespace {

// kVisc: the viscosity term is compiled in (physics.viscosity_alpha > 0), chosen per launch.
// kShift: sph.shifting = "fickian" (shifting.cuh): the concentration gradient summed beside,
// shift[i] = (shiftGradient, 0) for integrateKernel.
template <class Kernel, bool kVisc, bool kShift>
struct Forces : PairEvaluator {
  // Staged per neighbour, computed once per staged particle: (x, y, z, m), (v, kind),
  // (1/rho, p).
  using Slots = StagedSlots<float4, float2>;
  static constexpr bool kMaskPass = true;  // the pair term is dear: see forEachInRange
  const float4* __restrict__ positions;
  const float4* __restrict__ vel;
  const float2* __restrict__ rhop;
  float4* __restrict__ acc;
  float4* __restrict__ shift;
  const PhysicsParams& P;
  const Kernel& k;
  MotionMaxima maxima;  // block maxima of |v|^2 and |a|^2 (forces.cuh)
  float4* s_vel = Slots::template array<0>();
  float2* s_rp = Slots::template array<1>();
  float4 vi4 = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  ForceSelf self;
  Vec3 a{0.0f, 0.0f, 0.0f};
  ShiftSums sh;

  __device__ Forces(const float4* pos, const float4* v, const float2* rp, float4* ac, float4* sf,
                    const PhysicsParams& p, const Kernel& kk, DeviceScalars* sc, uint32_t* max2)
      : positions(pos), vel(v), rhop(rp), acc(ac), shift(sf), P(p), k(kk), maxima{max2, sc} {}
  __device__ __forceinline__ bool isSelf(const PieceThread& t) {
    if (t.active) vi4 = vel[t.i];
    return t.active && kindOf(vi4) == kFluid;
  }
  __device__ __forceinline__ void noSelf(const PieceThread& t) {  // walls only: no acceleration
    if (t.active && t.sub == 0) acc[t.i] = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
    if (kShift && t.active && t.sub == 0) shift[t.i] = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  }
  __device__ __forceinline__ void begin() {
    maxima.reset();
  }
  __device__ __forceinline__ void loadSelf(const PieceThread& t, float4 xi) {
    if (t.active) {
      const float2 q = rhop[t.i];
      self.x = Vec3{xi.x, xi.y, xi.z};
      self.v = Vec3{vi4.x, vi4.y, vi4.z};
      self.rho = q.x;
      self.inv_rho = 1.0f / q.x;
      self.p = q.y;
    } else {
      self = ForceSelf{Vec3{0, 0, 0}, Vec3{0, 0, 0}, 1.0f, 1.0f, 0.0f};
    }
  }
  __device__ __forceinline__ void stage(int slot, uint32_t j) {
    s_vel[slot] = vel[j];
    const float2 q = rhop[j];
    s_rp[slot] = make_float2(1.0f / q.x, q.y);
  }
  __device__ __forceinline__ float support2() const { return P.support2; }
  __device__ __forceinline__ void pair(const StagedPair& p) {
    const float4 pj = p.xj;
    const float4 vj = s_vel[p.s];
    const float2 q = s_rp[p.s];
    // Boundary neighbours enter with their wall pressure and density (Adami et al. 2012,
    // from launchWallPressure) and zero velocity.
    const bool bnd = baseKind(kindOf(vj)) != kFluid;
    const Vec3 v_j = bnd ? Vec3{0.0f, 0.0f, 0.0f} : Vec3{vj.x, vj.y, vj.z};
    const float inv_rho_j = q.x;
    const float p_j = q.y;
    a += pairAccelerationT<Kernel, true, kVisc>(k, P, self, Vec3{pj.x, pj.y, pj.z}, v_j, pj.w,
                                                inv_rho_j, p_j);
    if (kShift) {
      // In range (forEachInRange tested the same rounded distance).
      const float r2 = p.r2();
      shiftingTerm(k, P, sh, p.r(), r2, k.gradFactor(r2), pj.w);
    }
  }
  __device__ __forceinline__ void reduce(int tpp) {
    a = P.gravity + Vec3{groupSum(a.x, tpp), groupSum(a.y, tpp), groupSum(a.z, tpp)};
    if (kShift) {
      sh.grad_c = Vec3{groupSum(sh.grad_c.x, tpp), groupSum(sh.grad_c.y, tpp),
                       groupSum(sh.grad_c.z, tpp)};
      sh.div_r = groupSum(sh.div_r, tpp);
    }
  }
  __device__ __forceinline__ void finish(const PieceThread& t, bool fluid) {
    if (t.active && t.sub == 0) {
      acc[t.i] = fluid ? make_float4(a.x, a.y, a.z, 0.0f) : make_float4(0.0f, 0.0f, 0.0f, 0.0f);
      if (kShift) {
        const Vec3 gc = fluid ? shiftGradient(P, sh) : Vec3{0.0f, 0.0f, 0.0f};
        shift[t.i] = make_float4(gc.x, gc.y, gc.z, 0.0f);
      }
      if (fluid) maxima.add(norm2(self.v), norm2(a));
    }
    maxima.flush();
  }
};

template <class Kernel, bool kVisc, bool kShift>
__global__ void forcesKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                             const float2* __restrict__ rhop, float4* __restrict__ acc,
                             float4* __restrict__ shift, DeviceNeighbours nb, PhysicsParams P,
                             Kernel k, DeviceScalars* __restrict__ scalars, int tpp) {
  __shared__ uint32_t s_max2[2];
  Forces<Kernel, kVisc, kShift> ev(pos, vel, rhop, acc, shift, P, k, scalars, s_max2);
  traversePiece(nb, ev, tpp);
}


// Symplectic Euler and wall collisions (integrateParticle, shared with the CPU backend; with
// shift: integrateShiftedParticle, sph.shifting), then the guards.
__global__ void integrateKernel(float4* __restrict__ pos, float4* __restrict__ vel,
                                const float4* __restrict__ acc, const float4* __restrict__ shift,
                                const float2* __restrict__ rhop, uint32_t n, float dt,
                                PhysicsParams P, DeviceScalars* __restrict__ scalars) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const float4 v4 = vel[i];
  if (kindOf(v4) != kFluid) return;
  const float4 x4 = pos[i], a4 = acc[i];
  Vec3 x{x4.x, x4.y, x4.z}, v{v4.x, v4.y, v4.z};
  if (shift) {
    const float4 s4 = shift[i];
    integrateShiftedParticle(P, dt, Vec3{a4.x, a4.y, a4.z}, Vec3{s4.x, s4.y, s4.z}, x, v);
  } else {
    integrateParticle(P.walls, dt, Vec3{a4.x, a4.y, a4.z}, x, v);
  }
  vel[i] = make_float4(v.x, v.y, v.z, v4.w);
  pos[i] = make_float4(x.x, x.y, x.z, x4.w);
  const uint32_t f = guardFlags(P, x, v, rhop[i].x);
  if (f) {
    atomicOr(&scalars->status, f);
    atomicMin(&scalars->first_bad, i);
  }
}

template <class Kernel, bool kShift>
void launchForcesS(const DeviceParticles& d, float4* acc, float4* shift,
                   const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                   const PhysicsParams& phys, Kernel k, DeviceScalars* scalars,
                   cudaStream_t stream, int tpp) {
  if (viscosityOn(phys))
    forcesKernel<Kernel, true, kShift>
        <<<num_pieces, threads, stagedBytes<Forces<Kernel, true, kShift>>(threads), stream>>>(
            d.pos, d.vel, d.rhop, acc, shift, nb, phys, k, scalars, tpp);
  else
    forcesKernel<Kernel, false, kShift>
        <<<num_pieces, threads, stagedBytes<Forces<Kernel, false, kShift>>(threads), stream>>>(
            d.pos, d.vel, d.rhop, acc, shift, nb, phys, k, scalars, tpp);
  CUDA_CHECK_LAUNCH();
}

template <class Kernel>
void launchForcesT(const DeviceParticles& d, float4* acc, float4* shift,
                   const DeviceNeighbours& nb, uint32_t num_pieces, int threads,
                   const PhysicsParams& phys, Kernel k, DeviceScalars* scalars,
                   cudaStream_t stream, int tpp) {
  if (shift)
    launchForcesS<Kernel, true>(d, acc, shift, nb, num_pieces, threads, phys, k, scalars, stream,
                                tpp);
  else
    launchForcesS<Kernel, false>(d, acc, nullptr, nb, num_pieces, threads, phys, k, scalars,
                                 stream, tpp);
}

}  // namespace

void launchForces(const DeviceParticles& d, float4* acc, const DeviceNeighbours& nb,
                  uint32_t num_pieces, int threads, const PhysicsParams& phys,
                  DeviceScalars* scalars, cudaStream_t stream, int tpp, float4* shift) {
  if (num_pieces == 0) return;
  if (phys.kernel == KernelType::kWendlandC2)
    launchForcesT(d, acc, shift, nb, num_pieces, threads, phys, WendlandC2::make(phys.h),
                  scalars, stream, tpp);
  else
    launchForcesT(d, acc, shift, nb, num_pieces, threads, phys, CubicSpline::make(phys.h),
                  scalars, stream, tpp);
}

void launchIntegrate(const DeviceParticles& d, const float4* acc, uint32_t n, float dt,
                     const PhysicsParams& phys, DeviceScalars* scalars, cudaStream_t stream,
                     const float4* shift) {
  if (n == 0) return;
  const int threads = 256;
  integrateKernel<<<(n + threads - 1) / threads, threads, 0, stream>>>(
      d.pos, d.vel, acc, shift, d.rhop, n, dt, phys, scalars);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
