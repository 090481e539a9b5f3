// Device stages of the distributed step (distribution.cuh). Each kernel makes per-particle
// decisions with the functions of halo_select.cuh; compaction, sorting and uniqueness are CUB's.
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_select.cuh>
#include <thrust/iterator/counting_iterator.h>

#include "cuda_check.cuh"
#include "distribution.cuh"
#include "halo_select.cuh"

namespace sph {

namespace {

constexpr int kThreads = 256;
uint32_t gridFor(uint32_t n) { return (n + kThreads - 1) / kThreads; }

__device__ uint32_t kindOf(const float4& v) { return __float_as_uint(v.w); }

__global__ void assignOwnersKernel(const float4* __restrict__ pos,
                                   const float4* __restrict__ vel, const uint32_t* __restrict__ id,
                                   const uint32_t* __restrict__ keys, uint32_t n,
                                   const uint64_t* __restrict__ split, int num_ranks,
                                   int me, PhysicsParams P, uint8_t* __restrict__ live,
                                   uint8_t* __restrict__ migrant, int* __restrict__ removed) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const uint32_t kind = kindOf(vel[i]);
  if (isGhost(kind)) {
    live[i] = 0;
    migrant[i] = 0;
    return;
  }
  if (P.outflow_remove && kind == kFluid) {
    const float4 x = pos[i];
    if (outsideDomain(P, x.x, x.y, x.z)) {
      live[i] = 0;
      migrant[i] = 0;
      atomicAdd(removed, 1);
      return;
    }
  }
  const int r = ownerOfSortKey(split, num_ranks, sortKeyHD(keys[i], id[i]));
  live[i] = r == me;
  migrant[i] = r != me;
}

__global__ void packRecordsKernel(DeviceParticles p, const uint32_t* __restrict__ keys,
                                  const uint32_t* __restrict__ idx, uint32_t n,
                                  const uint64_t* __restrict__ split, int num_ranks,
                                  ParticleRecord* __restrict__ out) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= n) return;
  const uint32_t j = idx[k];
  const float4 x = p.pos[j], v = p.vel[j];
  const float2 q = p.rhop[j];
  ParticleRecord r;
  r.x = x.x, r.y = x.y, r.z = x.z, r.mass = x.w;
  r.vx = v.x, r.vy = v.y, r.vz = v.z, r.kind = __float_as_uint(v.w);
  r.rho = q.x, r.p = q.y;
  r.id = p.id[j];
  r.aux = split ? uint32_t(ownerOfSortKey(split, num_ranks, sortKeyHD(keys[j], r.id))) : 0u;
  out[k] = r;
}

__global__ void unpackRecordsKernel(const ParticleRecord* __restrict__ in, uint32_t n,
                                    DeviceParticles p, uint32_t offset, uint32_t kind_or,
                                    uint8_t* __restrict__ live) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= n) return;
  const ParticleRecord r = in[k];
  const uint32_t i = offset + k;
  p.pos[i] = make_float4(r.x, r.y, r.z, r.mass);
  p.vel[i] = make_float4(r.vx, r.vy, r.vz, __uint_as_float(r.kind | kind_or));
  p.rhop[i] = make_float2(r.rho, r.p);
  p.id[i] = r.id;
  live[i] = 1;
}

__global__ void haloCandidatesKernel(const uint32_t* __restrict__ keys,
                                     const uint8_t* __restrict__ live, uint32_t n, int shift,
                                     const uint64_t* __restrict__ split, int num_ranks,
                                     int me, uint8_t* __restrict__ cand, int* __restrict__ span) {
  const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  int lo = 0, hi = 0;
  const bool c =
      live[i] && neighbourRankSpan(split, num_ranks, blockKeyOf(keys[i], shift), shift, me, &lo, &hi);
  cand[i] = c;
  if (c) {
    atomicMin(&span[0], lo);
    atomicMax(&span[1], hi);
  }
}

__global__ void facingFlagsKernel(const uint32_t* __restrict__ cand_idx, uint32_t nc,
                                  const uint32_t* __restrict__ keys, int shift,
                                  const uint64_t* __restrict__ split, int num_ranks,
                                  int peer, uint32_t* __restrict__ block,
                                  uint8_t* __restrict__ flag) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= nc) return;
  const uint32_t b = blockKeyOf(keys[cand_idx[k]], shift);
  block[k] = b;
  flag[k] = blockFacesRank(split, num_ranks, b, shift, peer);
}

__global__ void touchFlagsKernel(const uint32_t* __restrict__ cand_idx, uint32_t nc,
                                 const uint32_t* __restrict__ keys, const float4* __restrict__ vel,
                                 int shift, const uint32_t* __restrict__ peer_blocks, int nb,
                                 uint8_t* __restrict__ fluid, uint8_t* __restrict__ wall) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= nc) return;
  const uint32_t i = cand_idx[k];
  const bool t = blockTouchesAny(peer_blocks, nb, blockKeyOf(keys[i], shift), shift);
  const bool f = baseKind(kindOf(vel[i])) == kFluid;
  fluid[k] = t && f;
  wall[k] = t && !f;
}

__global__ void gatherKeysKernel(const uint32_t* __restrict__ keys, const uint32_t* __restrict__ idx,
                                 uint32_t n, uint32_t* __restrict__ out) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k < n) out[k] = keys[idx[k]];
}

__global__ void invertKernel(const uint32_t* __restrict__ perm, uint32_t n, uint32_t* __restrict__ inv) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k < n) inv[perm[k]] = k;
}

__global__ void remapKernel(uint32_t* __restrict__ idx, uint32_t n, const uint32_t* __restrict__ inv) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k < n) idx[k] = inv[idx[k]];
}

__global__ void remapRangeKernel(uint32_t base, uint32_t n, const uint32_t* __restrict__ inv,
                                 uint32_t* __restrict__ out) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k < n) out[k] = inv[base + k];
}

__global__ void gatherWordsKernel(const uint32_t* __restrict__ base, int w,
                                  const uint32_t* __restrict__ idx, uint32_t n,
                                  uint32_t* __restrict__ out) {
  const uint32_t t = blockIdx.x * blockDim.x + threadIdx.x;
  if (t >= n * uint32_t(w)) return;
  const uint32_t k = t / w, c = t % w;
  out[t] = base[std::size_t(idx[k]) * w + c];
}

__global__ void scatterWordsKernel(uint32_t* __restrict__ base, int w,
                                   const uint32_t* __restrict__ idx, uint32_t n,
                                   const uint32_t* __restrict__ in) {
  const uint32_t t = blockIdx.x * blockDim.x + threadIdx.x;
  if (t >= n * uint32_t(w)) return;
  const uint32_t k = t / w, c = t % w;
  base[std::size_t(idx[k]) * w + c] = in[t];
}

__global__ void markPiecesKernel(const uint32_t* __restrict__ piece_start, uint32_t num_pieces,
                                 const uint32_t* __restrict__ idx, uint32_t n,
                                 uint8_t* __restrict__ flag) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= n) return;
  flag[pieceOfIndex(piece_start, num_pieces, idx[k])] = 1;  // benign race: all write 1
}

__global__ void gatherPiecesKernel(const uint32_t* __restrict__ order, uint32_t m,
                                   const uint32_t* __restrict__ piece_start,
                                   const uint32_t* __restrict__ piece_count,
                                   const uint32_t* __restrict__ piece_block,
                                   uint32_t* __restrict__ out_start,
                                   uint32_t* __restrict__ out_count,
                                   uint32_t* __restrict__ out_block) {
  const uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= m) return;
  const uint32_t p = order[k];
  out_start[k] = piece_start[p];
  out_count[k] = piece_count[p];
  out_block[k] = piece_block[p];
}

__global__ void mergeOrderKernel(const uint32_t* __restrict__ own_keys,
                                 const uint32_t* __restrict__ own_ids, uint32_t n_own,
                                 const uint32_t* __restrict__ ghost_keys,
                                 const uint32_t* __restrict__ ghost_perm,
                                 const uint32_t* __restrict__ ghost_ids, uint32_t n_ghost,
                                 uint32_t* __restrict__ perm, uint32_t* __restrict__ keys) {
  const uint32_t t = blockIdx.x * blockDim.x + threadIdx.x;
  if (t < n_own) {
    const uint32_t k = own_keys[t];
    const uint32_t d =
        t + countBelow(ghost_keys, ghost_ids, ghost_perm, n_ghost, sortKeyHD(k, own_ids[t]));
    perm[d] = t;
    keys[d] = k;
  } else if (t < n_own + n_ghost) {
    const uint32_t j = t - n_own, g = ghost_perm[j], k = ghost_keys[j];
    const uint32_t d = j + countBelow(own_keys, own_ids, nullptr, n_own, sortKeyHD(k, ghost_ids[g]));
    perm[d] = n_own + g;
    keys[d] = k;
  }
}

__global__ void classifyPiecesKernel(const uint32_t* __restrict__ piece_block,
                                     const uint32_t* __restrict__ block_keys, uint32_t num_pieces,
                                     int block_shift, const uint64_t* __restrict__ split,
                                     int num_ranks, int me, uint8_t* __restrict__ border,
                                     uint8_t* __restrict__ interior) {
  const uint32_t p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= num_pieces) return;
  int lo = 0, hi = 0;
  const bool exporting = border[p] != 0;
  const bool inside = num_ranks > 1 && !neighbourRankSpan(split, num_ranks, block_keys[piece_block[p]],
                                                          block_shift, me, &lo, &hi);
  border[p] = !exporting && !inside;
  interior[p] = !exporting && inside;
}

}  // namespace

void launchAssignOwners(const float4* pos, const float4* vel, const uint32_t* id,
                        const uint32_t* keys, uint32_t n, const uint64_t* split, int num_ranks,
                        int me, const PhysicsParams& phys, uint8_t* live, uint8_t* migrant,
                        int* removed, cudaStream_t stream) {
  if (n == 0) return;
  assignOwnersKernel<<<gridFor(n), kThreads, 0, stream>>>(pos, vel, id, keys, n, split, num_ranks,
                                                          me, phys, live, migrant, removed);
  CUDA_CHECK_LAUNCH();
}

void launchPackRecords(DeviceParticles p, const uint32_t* keys, const uint32_t* idx, uint32_t n,
                       const uint64_t* split, int num_ranks, ParticleRecord* out,
                       cudaStream_t stream) {
  if (n == 0) return;
  packRecordsKernel<<<gridFor(n), kThreads, 0, stream>>>(p, keys, idx, n, split, num_ranks, out);
  CUDA_CHECK_LAUNCH();
}

void launchUnpackRecords(const ParticleRecord* in, uint32_t n, DeviceParticles p, uint32_t offset,
                         uint32_t kind_or, uint8_t* live, cudaStream_t stream) {
  if (n == 0) return;
  unpackRecordsKernel<<<gridFor(n), kThreads, 0, stream>>>(in, n, p, offset, kind_or, live);
  CUDA_CHECK_LAUNCH();
}

void launchHaloCandidates(const uint32_t* keys, const uint8_t* live, uint32_t n, int block_shift,
                          const uint64_t* split, int num_ranks, int me, uint8_t* cand,
                          int* span, cudaStream_t stream) {
  if (n == 0) return;
  haloCandidatesKernel<<<gridFor(n), kThreads, 0, stream>>>(keys, live, n, block_shift, split,
                                                            num_ranks, me, cand, span);
  CUDA_CHECK_LAUNCH();
}

void launchFacingFlags(const uint32_t* cand_idx, uint32_t nc, const uint32_t* keys,
                       int block_shift, const uint64_t* split, int num_ranks, int peer,
                       uint32_t* block, uint8_t* flag, cudaStream_t stream) {
  if (nc == 0) return;
  facingFlagsKernel<<<gridFor(nc), kThreads, 0, stream>>>(cand_idx, nc, keys, block_shift, split,
                                                          num_ranks, peer, block, flag);
  CUDA_CHECK_LAUNCH();
}

void launchTouchFlags(const uint32_t* cand_idx, uint32_t nc, const uint32_t* keys,
                      const float4* vel, int block_shift, const uint32_t* peer_blocks, int nb,
                      uint8_t* fluid, uint8_t* wall, cudaStream_t stream) {
  if (nc == 0) return;
  touchFlagsKernel<<<gridFor(nc), kThreads, 0, stream>>>(cand_idx, nc, keys, vel, block_shift,
                                                         peer_blocks, nb, fluid, wall);
  CUDA_CHECK_LAUNCH();
}

std::size_t selectTempBytes(uint32_t n) {
  std::size_t a = 0, b = 0;
  CUDA_CHECK(cub::DeviceSelect::Flagged(nullptr, a, thrust::counting_iterator<uint32_t>(0),
                                        (const uint8_t*)nullptr, (uint32_t*)nullptr,
                                        (int*)nullptr, (long long)n));
  CUDA_CHECK(cub::DeviceSelect::Flagged(nullptr, b, (const uint32_t*)nullptr,
                                        (const uint8_t*)nullptr, (uint32_t*)nullptr,
                                        (int*)nullptr, (long long)n));
  return a > b ? a : b;
}

void launchSelectFlagged(void* temp, std::size_t temp_bytes, const uint32_t* in,
                         const uint8_t* flags, uint32_t n, uint32_t* out, int* d_num,
                         cudaStream_t stream) {
  if (in)
    CUDA_CHECK(cub::DeviceSelect::Flagged(temp, temp_bytes, in, flags, out, d_num, (long long)n,
                                          stream));
  else
    CUDA_CHECK(cub::DeviceSelect::Flagged(temp, temp_bytes, thrust::counting_iterator<uint32_t>(0),
                                          flags, out, d_num, (long long)n, stream));
}

std::size_t uniqueTempBytes(uint32_t n) {
  std::size_t a = 0, b = 0;
  CUDA_CHECK(cub::DeviceRadixSort::SortKeys(nullptr, a, (const uint32_t*)nullptr,
                                            (uint32_t*)nullptr, n));
  CUDA_CHECK(cub::DeviceSelect::Unique(nullptr, b, (const uint32_t*)nullptr, (uint32_t*)nullptr,
                                       (int*)nullptr, (long long)n));
  return a > b ? a : b;
}

void launchSortUnique(void* temp, std::size_t temp_bytes, const uint32_t* keys, uint32_t* scratch,
                      uint32_t n, uint32_t* out, int* d_num, cudaStream_t stream) {
  CUDA_CHECK(cub::DeviceRadixSort::SortKeys(temp, temp_bytes, keys, scratch, n, 0, 32, stream));
  CUDA_CHECK(cub::DeviceSelect::Unique(temp, temp_bytes, scratch, out, d_num, (long long)n, stream));
}

void launchGatherKeys(const uint32_t* keys, const uint32_t* idx, uint32_t n, uint32_t* out,
                      cudaStream_t stream) {
  if (n == 0) return;
  gatherKeysKernel<<<gridFor(n), kThreads, 0, stream>>>(keys, idx, n, out);
  CUDA_CHECK_LAUNCH();
}

void launchInvert(const uint32_t* perm, uint32_t n, uint32_t* inv, cudaStream_t stream) {
  if (n == 0) return;
  invertKernel<<<gridFor(n), kThreads, 0, stream>>>(perm, n, inv);
  CUDA_CHECK_LAUNCH();
}

void launchRemap(uint32_t* idx, uint32_t n, const uint32_t* inv, cudaStream_t stream) {
  if (n == 0) return;
  remapKernel<<<gridFor(n), kThreads, 0, stream>>>(idx, n, inv);
  CUDA_CHECK_LAUNCH();
}

void launchRemapRange(uint32_t base, uint32_t n, const uint32_t* inv, uint32_t* out,
                      cudaStream_t stream) {
  if (n == 0) return;
  remapRangeKernel<<<gridFor(n), kThreads, 0, stream>>>(base, n, inv, out);
  CUDA_CHECK_LAUNCH();
}

void launchGatherWords(const uint32_t* base, int w, const uint32_t* idx, uint32_t n,
                       uint32_t* out, cudaStream_t stream) {
  if (n == 0) return;
  gatherWordsKernel<<<gridFor(n * uint32_t(w)), kThreads, 0, stream>>>(base, w, idx, n, out);
  CUDA_CHECK_LAUNCH();
}

void launchScatterWords(uint32_t* base, int w, const uint32_t* idx, uint32_t n,
                        const uint32_t* in, cudaStream_t stream) {
  if (n == 0) return;
  scatterWordsKernel<<<gridFor(n * uint32_t(w)), kThreads, 0, stream>>>(base, w, idx, n, in);
  CUDA_CHECK_LAUNCH();
}

void launchMarkPieces(const uint32_t* piece_start, uint32_t num_pieces, const uint32_t* idx,
                      uint32_t n, uint8_t* flag, cudaStream_t stream) {
  if (n == 0 || num_pieces == 0) return;
  markPiecesKernel<<<gridFor(n), kThreads, 0, stream>>>(piece_start, num_pieces, idx, n, flag);
  CUDA_CHECK_LAUNCH();
}

void launchGatherPieces(const uint32_t* order, uint32_t m, const uint32_t* piece_start,
                        const uint32_t* piece_count, const uint32_t* piece_block,
                        uint32_t* out_start, uint32_t* out_count, uint32_t* out_block,
                        cudaStream_t stream) {
  if (m == 0) return;
  gatherPiecesKernel<<<gridFor(m), kThreads, 0, stream>>>(order, m, piece_start, piece_count,
                                                          piece_block, out_start, out_count,
                                                          out_block);
  CUDA_CHECK_LAUNCH();
}

void launchClassifyPieces(const uint32_t* piece_block, const uint32_t* block_keys,
                          uint32_t num_pieces, int block_shift, const uint64_t* split,
                          int num_ranks, int me, uint8_t* border, uint8_t* interior,
                          cudaStream_t stream) {
  if (num_pieces == 0) return;
  classifyPiecesKernel<<<gridFor(num_pieces), kThreads, 0, stream>>>(
      piece_block, block_keys, num_pieces, block_shift, split, num_ranks, me, border, interior);
  CUDA_CHECK_LAUNCH();
}

void launchMergeOrder(const uint32_t* own_keys, const uint32_t* own_ids, uint32_t n_own,
                      const uint32_t* ghost_keys, const uint32_t* ghost_perm,
                      const uint32_t* ghost_ids, uint32_t n_ghost, uint32_t* perm, uint32_t* keys,
                      cudaStream_t stream) {
  const uint32_t n = n_own + n_ghost;
  if (n == 0) return;
  mergeOrderKernel<<<gridFor(n), kThreads, 0, stream>>>(own_keys, own_ids, n_own, ghost_keys,
                                                        ghost_perm, ghost_ids, n_ghost, perm, keys);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
