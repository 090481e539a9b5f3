// Launchers of stage 3 (paper 3.2): the block list from sorted keys by run-length encoding
// (occupied blocks with their first index and count), then B', the pieces of at most N
// particles that size the density/force/surface launches. No dense grid: neighbour blocks are
// found by binary search over the sorted occupied block keys (morton.cuh, neighbourRange).
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

namespace sph {

// The neighbour structure as the per-piece kernels read it.
struct DeviceNeighbours {
  const uint32_t* block_keys;   // num_blocks, ascending
  const uint32_t* block_start;  // num_blocks + 1 (last = n)
  const uint32_t* piece_start;  // num_pieces
  const uint32_t* piece_count;
  const uint32_t* piece_block;
  int num_blocks;
  int block_shift;
  int prune;  // 1: the pair passes skip candidates out of reach of the piece's box (traversal.cuh)
};

// CUB temporary storage for the block passes over n particles.
std::size_t blocksTempBytes(uint32_t n);

// Run-length pass: block_keys[b], counts[b] for the num_blocks runs of equal key >> 3s;
// *d_num_blocks (device) receives num_blocks.
void launchBlockRuns(void* temp, std::size_t temp_bytes, const uint32_t* sorted_keys, uint32_t n,
                     int block_shift, uint32_t* block_keys, uint32_t* counts, int* d_num_blocks,
                     cudaStream_t stream);

// From the counts of num_blocks blocks: block_start (exclusive scan, block_start[nb] = n),
// pieces per block, their offsets (scan into piece_offset, a scratch array of num_blocks) and
// the piece arrays; *d_num_pieces (device) receives the number of pieces.
void launchPieces(void* temp, std::size_t temp_bytes, const uint32_t* counts, int num_blocks,
                  uint32_t n, int max_per_piece, uint32_t* block_start, uint32_t* piece_offset,
                  uint32_t* piece_start, uint32_t* piece_count, uint32_t* piece_block,
                  int* d_num_pieces, cudaStream_t stream);

}  // namespace sph
