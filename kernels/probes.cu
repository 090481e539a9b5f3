// The probe sample on the device (probes_launch.cuh): one thread per particle, block-wide
// reductions of the maxima and counts, then one integer atomic per block and word. Built with
// -fmad=false (CMakeLists.txt) so that every term rounds as on the host.
#include <cub/block/block_reduce.cuh>

#include "cuda_check.cuh"
#include "probes_launch.cuh"

namespace sph {

namespace {

constexpr int kProbeThreads = 256;

struct MaxOp {
  __device__ unsigned long long operator()(unsigned long long a, unsigned long long b) const {
    return a < b ? b : a;
  }
};

using BlockReduce = cub::BlockReduce<unsigned long long, kProbeThreads>;

// Block-wide max / sum of v, added to *word by thread 0 when it is not 0 (0 is the identity of
// both). Every thread of the block calls it.
__device__ void blockMaxInto(BlockReduce::TempStorage& temp, unsigned long long v,
                             unsigned long long* word) {
  const unsigned long long m = BlockReduce(temp).Reduce(v, MaxOp());
  if (threadIdx.x == 0 && m != 0) atomicMax(word, m);
  __syncthreads();  // temp is reused by the next reduction
}
__device__ void blockSumInto(BlockReduce::TempStorage& temp, unsigned long long v,
                             unsigned long long* word) {
  const unsigned long long s = BlockReduce(temp).Sum(v);
  if (threadIdx.x == 0 && s != 0) atomicAdd(word, s);
  __syncthreads();
}

__device__ bool inBox(const ProbeGroup& g, double x, double y, double z) {
  return x >= g.lo[0] && x <= g.hi[0] && y >= g.lo[1] && y <= g.hi[1] && z >= g.lo[2] &&
         z <= g.hi[2];
}

__global__ void __launch_bounds__(kProbeThreads)
    probeSampleKernel(DeviceParticles d, uint32_t n, ProbeParams P,
                      const ProbeGroup* __restrict__ groups, const ProbePoint* __restrict__ points,
                      const ProbeGauge* __restrict__ gauges, unsigned long long* __restrict__ words,
                      ProbeRow* __restrict__ rows, uint32_t row_cap) {
  __shared__ BlockReduce::TempStorage temp;
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  float4 vi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (i < n) vi = d.vel[i];
  const bool fluid = i < n && __float_as_uint(vi.w) == kFluid;
  if (!__syncthreads_or(fluid)) return;  // the whole block: walls, ghosts or past n
  float4 xi = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  float2 ri = make_float2(1.0f, 0.0f);
  if (fluid) xi = d.pos[i], ri = d.rhop[i];
  const double x = xi.x, y = xi.y, z = xi.z;
  const double vol = double(xi.w) / double(ri.x);
  unsigned long long* tail = words + probeWordSum(P);

  if (fluid) {
    for (uint32_t g = 0; g < P.n_groups; ++g) {
      const ProbeGroup G = groups[g];
      if (!inBox(G, x, y, z)) continue;
      for (uint32_t k = G.first; k < G.first + G.count; ++k) {
        const ProbePoint at = points[k];
        double wv;
        if (!probeWeight(P, at, x, y, z, vol, &wv)) continue;
        const unsigned long long slot = atomicAdd(tail + kWordRows, 1ull);
        if (slot >= row_cap) continue;
        ProbeRow r;
        r.point = k;
        r.id = d.id[i];
        r.w = wv;
        probeValues(at.quantity, wv, ri.y, ri.x, vi.x, vi.y, vi.z, r.q);
        rows[slot] = r;
      }
    }
    const uint32_t n_max = probeMaxima(P);
    for (uint32_t g = 0; g < P.n_gauges; ++g) {
      const ProbeGauge G = gauges[g];
      if (G.count == 0) continue;
      const double dx = x - G.x, dy = y - G.y, rh2 = dx * dx + dy * dy;
      if (!(rh2 < P.support2)) continue;
      double k_lo, k_hi;
      gaugeLevels(P, G, rh2, z, &k_lo, &k_hi);
      for (double kk = k_lo; kk <= k_hi; kk += 1.0) {
        const long long share = gaugeShare(P, G, rh2, z, vol, kk);
        if (share != 0)
          atomicAdd(words + n_max + G.first + uint32_t(kk), static_cast<unsigned long long>(share));
      }
    }
  }

  // Maxima and counts: the whole block takes part in each reduction (the loop bounds and the
  // gauge kinds are the same for every thread).
  uint32_t m = 0;
  for (uint32_t g = 0; g < P.n_gauges; ++g, ++m) {
    const ProbeGauge G = gauges[g];
    if (G.count != 0) continue;
    unsigned long long v = 0;
    if (fluid) {
      const double dx = x - G.x, dy = y - G.y, rh2 = dx * dx + dy * dy;
      if (rh2 <= P.h2) v = orderedBits(z);
    }
    blockMaxInto(temp, v, words + m);
  }
  if (P.front) {
    double f;
    blockMaxInto(temp, fluid && frontValue(P, x, y, z, &f) ? orderedBits(f) : 0ull, words + m);
    ++m;
  }
  if (P.density) {
    const double dev = densityDeviation(P, ri.x);
    blockMaxInto(temp, fluid ? orderedBits(dev) : 0ull, words + m);
    blockSumInto(temp, fluid ? static_cast<unsigned long long>(deviationFixed(dev)) : 0ull,
                 tail + kWordDevSum);
    blockSumInto(temp, fluid ? 1ull : 0ull, tail + kWordFluidCount);
  }
  blockSumInto(temp, fluid ? 1ull : 0ull, tail + kWordFluidAll);
}

}  // namespace

void launchProbeSample(const DeviceParticles& d, uint32_t n, const ProbeParams& P,
                       const ProbeGroup* groups, const ProbePoint* points, const ProbeGauge* gauges,
                       unsigned long long* words, ProbeRow* rows, uint32_t row_cap,
                       cudaStream_t stream) {
  if (n == 0) return;
  const uint32_t blocks = (n + kProbeThreads - 1) / kProbeThreads;
  probeSampleKernel<<<blocks, kProbeThreads, 0, stream>>>(d, n, P, groups, points, gauges, words,
                                                          rows, row_cap);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
