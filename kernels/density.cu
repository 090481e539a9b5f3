// Stage 4 (paper 3.3, Figure 4): rho_i = sum_j m_j W(r_ij) over the 27 neighbour blocks.
#include "cuda_check.cuh"
#include "density.cuh"
#include "neighbour_staging.cuh"
#include "pair_terms.cuh"

namespace sph {

namespace {

template <class Kernel>
__global__ void densityKernel(const float4* __restrict__ pos, const float4* __restrict__ vel,
                              float2* __restrict__ rhop, DeviceNeighbours nb, PhysicsParams P,
                              Kernel k) {
  extern __shared__ float4 s_pos[];  // (x, y, z, m) of the staged particles
  __shared__ StagedRanges r;
  const uint32_t piece = blockIdx.x;
  const uint32_t count = nb.piece_count[piece];
  const uint32_t i = nb.piece_start[piece] + threadIdx.x;
  const bool active = threadIdx.x < count;
  const bool fluid = active && kindOf(vel[i]) == kFluid;
  // Pieces without fluid (walls) need no neighbours: boundary density is rho0 by definition.
  if (!__syncthreads_or(fluid)) {
    if (active) rhop[i] = make_float2(P.eos.rho0, 0.0f);
    return;
  }
  loadStagedRanges(nb, piece, r);
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (active) xi = pos[i];
  const float support2 = P.support2;
  float rho = 0.0f;
  forEachStaged(
      r, [&](int slot, uint32_t j) { s_pos[slot] = pos[j]; },
      [&](int m) {
        if (!fluid) return;
        for (int s = 0; s < m; ++s) {
          const float4 pj = s_pos[s];
          const float r2 = distance2Rn(xi.x, xi.y, xi.z, pj.x, pj.y, pj.z);
          if (r2 < support2) rho += densityTerm(k, pj.w, r2);
        }
      });
  if (active)
    rhop[i] = fluid ? make_float2(rho, P.eos.pressure(rho)) : make_float2(P.eos.rho0, 0.0f);
}

template <class Kernel>
void launchDensityT(const DeviceParticles& d, const DeviceNeighbours& nb, uint32_t num_pieces,
                    int threads, const PhysicsParams& phys, Kernel k, cudaStream_t stream) {
  const std::size_t smem = std::size_t(threads) * sizeof(float4);
  densityKernel<Kernel><<<num_pieces, threads, smem, stream>>>(d.pos, d.vel, d.rhop, nb, phys, k);
  CUDA_CHECK_LAUNCH();
}

}  // namespace

void launchDensity(const DeviceParticles& d, const DeviceNeighbours& nb, uint32_t num_pieces,
                   int threads, const PhysicsParams& phys, cudaStream_t stream) {
  if (num_pieces == 0) return;
  if (phys.kernel == KernelType::kWendlandC2)
    launchDensityT(d, nb, num_pieces, threads, phys, WendlandC2::make(phys.h), stream);
  else
    launchDensityT(d, nb, num_pieces, threads, phys, CubicSpline::make(phys.h), stream);
}

}  // namespace sph
