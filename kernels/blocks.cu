// Stage 3 (paper 3.2): block list by run-length encoding of the sorted block keys, then the
// split into pieces of at most N particles (B'). The paper finds first index and count with
// atomicMin/atomicInc into per-block slots; a run-length pass over the sorted keys gives the
// same list without any dense per-block array.
#include <cub/device/device_run_length_encode.cuh>
#include <cub/device/device_scan.cuh>
#include <thrust/iterator/transform_iterator.h>

#include <algorithm>

#include "blocks.cuh"
#include "cuda_check.cuh"

namespace sph {

namespace {

struct BlockKeyOp {
  int shift3;
  __host__ __device__ uint32_t operator()(uint32_t key) const { return key >> shift3; }
};

struct PiecesOp {
  uint32_t n_max;
  __host__ __device__ uint32_t operator()(uint32_t count) const {
    return (count + n_max - 1) / n_max;
  }
};

// One thread per block: writes its pieces (block b starts at block_start[b]; its pieces at
// piece_offset[b]). The last block also writes the sentinel block_start[nb] = n and the total.
__global__ void piecesKernel(const uint32_t* __restrict__ counts,
                             uint32_t* __restrict__ block_start,
                             const uint32_t* __restrict__ piece_offset, int num_blocks,
                             uint32_t n, uint32_t n_max, uint32_t* __restrict__ piece_start,
                             uint32_t* __restrict__ piece_count,
                             uint32_t* __restrict__ piece_block, int* __restrict__ num_pieces) {
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= num_blocks) return;
  const uint32_t start = block_start[b], count = counts[b];
  uint32_t o = piece_offset[b];
  for (uint32_t s = 0; s < count; s += n_max, ++o) {
    piece_start[o] = start + s;
    piece_count[o] = min(n_max, count - s);
    piece_block[o] = uint32_t(b);
  }
  if (b == num_blocks - 1) {
    block_start[num_blocks] = n;
    *num_pieces = int(o);
  }
}

using KeyIt = thrust::transform_iterator<BlockKeyOp, const uint32_t*>;
using PieceIt = thrust::transform_iterator<PiecesOp, const uint32_t*>;

}  // namespace

std::size_t blocksTempBytes(uint32_t n) {
  std::size_t rle = 0, scan1 = 0, scan2 = 0;
  const int ni = int(n);
  KeyIt kin(nullptr, BlockKeyOp{0});
  CUDA_CHECK(cub::DeviceRunLengthEncode::Encode(nullptr, rle, kin, (uint32_t*)nullptr,
                                                (uint32_t*)nullptr, (int*)nullptr, ni));
  CUDA_CHECK(cub::DeviceScan::ExclusiveSum(nullptr, scan1, (const uint32_t*)nullptr,
                                           (uint32_t*)nullptr, ni));
  PieceIt pin(nullptr, PiecesOp{1});
  CUDA_CHECK(cub::DeviceScan::ExclusiveSum(nullptr, scan2, pin, (uint32_t*)nullptr, ni));
  return std::max({rle, scan1, scan2});
}

void launchBlockRuns(void* temp, std::size_t temp_bytes, const uint32_t* sorted_keys, uint32_t n,
                     int block_shift, uint32_t* block_keys, uint32_t* counts, int* d_num_blocks,
                     cudaStream_t stream) {
  KeyIt kin(sorted_keys, BlockKeyOp{3 * block_shift});
  CUDA_CHECK(cub::DeviceRunLengthEncode::Encode(temp, temp_bytes, kin, block_keys, counts,
                                                d_num_blocks, int(n), stream));
}

void launchPieces(void* temp, std::size_t temp_bytes, const uint32_t* counts, int num_blocks,
                  uint32_t n, int max_per_piece, uint32_t* block_start, uint32_t* piece_offset,
                  uint32_t* piece_start, uint32_t* piece_count, uint32_t* piece_block,
                  int* d_num_pieces, cudaStream_t stream) {
  if (num_blocks <= 0) return;
  std::size_t bytes = temp_bytes;
  CUDA_CHECK(cub::DeviceScan::ExclusiveSum(temp, bytes, counts, block_start, num_blocks, stream));
  PieceIt pin(counts, PiecesOp{uint32_t(max_per_piece)});
  bytes = temp_bytes;
  CUDA_CHECK(cub::DeviceScan::ExclusiveSum(temp, bytes, pin, piece_offset, num_blocks, stream));
  const int threads = 256;
  piecesKernel<<<(num_blocks + threads - 1) / threads, threads, 0, stream>>>(
      counts, block_start, piece_offset, num_blocks, n, uint32_t(max_per_piece), piece_start,
      piece_count, piece_block, d_num_pieces);
  CUDA_CHECK_LAUNCH();
}

}  // namespace sph
