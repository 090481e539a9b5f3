// Stage 4 (paper 3.3, Figure 4): rho_i = sum_j m_j W(r_ij) over the 27 neighbour blocks, then
// the wall pressure of boundary particles from the fluid just computed.
#include "cuda_check.cuh"
#include "density.cuh"
#include "neighbour_staging.cuh"
#include "pair_terms.cuh"

namespace sph {

namespace {

template <class Kernel>
__global__ void fluidDensityKernel(const float4* __restrict__ pos,
                                   const float4* __restrict__ vel, float2* __restrict__ rhop,
                                   DeviceNeighbours nb, PhysicsParams P, Kernel k, int tpp) {
  extern __shared__ float4 s_pos[];  // (x, y, z, m) of the staged particles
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
  forEachStaged(
      r, [&](int slot, uint32_t j) { s_pos[slot] = pos[j]; },
      [&](int m) {
        if (!fluid) return;
        for (int s = sub; s < m; s += tpp) {
          const float4 pj = s_pos[s];
          const float r2 = distance2Rn(xi.x, xi.y, xi.z, pj.x, pj.y, pj.z);
          if (r2 < support2) rho += densityTerm(k, pj.w, r2);
        }
      });
  rho = groupSum(rho, tpp);
  if (fluid && sub == 0) rhop[i] = make_float2(rho, P.eos.pressure(rho));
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

template <class Kernel>
void launchPasses(bool wall_pass, const DeviceParticles& d, const DeviceNeighbours& nb,
                  uint32_t num_pieces, int threads, const PhysicsParams& phys, Kernel k,
                  cudaStream_t stream, int tpp) {
  if (!wall_pass) {
    const std::size_t smem = std::size_t(threads) * sizeof(float4);
    fluidDensityKernel<Kernel>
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
                cudaStream_t stream, int tpp) {
  if (num_pieces == 0) return;
  if (phys.kernel == KernelType::kWendlandC2)
    launchPasses(wall_pass, d, nb, num_pieces, threads, phys, WendlandC2::make(phys.h), stream,
                 tpp);
  else
    launchPasses(wall_pass, d, nb, num_pieces, threads, phys, CubicSpline::make(phys.h), stream,
                 tpp);
}

}  // namespace

void launchFluidDensity(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        cudaStream_t stream, int tpp) {
  launchPass(false, d, nb, num_pieces, threads, phys, stream, tpp);
}

void launchWallPressure(const DeviceParticles& d, const DeviceNeighbours& nb,
                        uint32_t num_pieces, int threads, const PhysicsParams& phys,
                        cudaStream_t stream, int tpp) {
  launchPass(true, d, nb, num_pieces, threads, phys, stream, tpp);
}

}  // namespace sph
