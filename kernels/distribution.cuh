// Launchers of the distributed step's device stages (src/dist/domain.h gives the order): owner
// ranks and migrant flags, packing and unpacking of particle records, halo candidates and the
// blocks they face, ghost export selection, compaction of the live particles for the sort, the
// inverse permutation, and gathers/scatters of the words a ghost refresh moves. The decisions
// are the host-device functions of halo_select.cuh, which the CPU backend calls too.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

#include "params.cuh"
#include "particle_record.cuh"
#include "sort_keys.cuh"

namespace sph {

// live[i] = particle i is owned here and stays; migrant[i] = owned here but its (key, id) lies in
// another rank's range. Ghosts (kGhostFlag) are neither: they are dropped. With
// phys.outflow_remove, a fluid particle outside the domain (outsideDomain) is neither too: it
// leaves the run, counted into *removed (an integer count: order-independent).
void launchAssignOwners(const float4* pos, const float4* vel, const uint32_t* id,
                        const uint32_t* keys, uint32_t n, const uint64_t* split, int num_ranks,
                        int me, const PhysicsParams& phys, uint8_t* live, uint8_t* migrant,
                        int* removed, cudaStream_t stream);

// out[k] = record of particle idx[k]; with split set, aux = the owner rank of its (key, id).
void launchPackRecords(DeviceParticles p, const uint32_t* keys, const uint32_t* idx, uint32_t n,
                       const uint64_t* split, int num_ranks, ParticleRecord* out,
                       cudaStream_t stream);

// Particles offset .. offset + n - 1 = in[0 .. n-1], kind |= kind_or; live = 1; keys computed
// by the caller afterwards.
void launchUnpackRecords(const ParticleRecord* in, uint32_t n, DeviceParticles p, uint32_t offset,
                         uint32_t kind_or, uint8_t* live, cudaStream_t stream);

// cand[i] = live particle whose block has a neighbour block in another rank's range; the lowest
// and highest such rank are atomically folded into span[0] (min) and span[1] (max).
void launchHaloCandidates(const uint32_t* keys, const uint8_t* live, uint32_t n, int block_shift,
                          const uint64_t* split, int num_ranks, int me, uint8_t* cand,
                          int* span, cudaStream_t stream);

// For the candidates cand_idx[0 .. nc-1]: block[k] = their block key, flag[k] = it faces `peer`.
void launchFacingFlags(const uint32_t* cand_idx, uint32_t nc, const uint32_t* keys,
                       int block_shift, const uint64_t* split, int num_ranks, int peer,
                       uint32_t* block, uint8_t* flag, cudaStream_t stream);

// For the candidates: fluid[k] / wall[k] = candidate k (of that base kind) has a block touching
// one of peer_blocks[0 .. nb-1] (sorted).
void launchTouchFlags(const uint32_t* cand_idx, uint32_t nc, const uint32_t* keys,
                      const float4* vel, int block_shift, const uint32_t* peer_blocks, int nb,
                      uint8_t* fluid, uint8_t* wall, cudaStream_t stream);

// CUB: out[0 .. *d_num) = in[k] where flags[k] (stable); in == nullptr selects k itself.
std::size_t selectTempBytes(uint32_t n);
void launchSelectFlagged(void* temp, std::size_t temp_bytes, const uint32_t* in,
                         const uint8_t* flags, uint32_t n, uint32_t* out, int* d_num,
                         cudaStream_t stream);
// CUB: sorted distinct values of keys[0 .. n) into out (scratch: n words), count to *d_num.
std::size_t uniqueTempBytes(uint32_t n);
void launchSortUnique(void* temp, std::size_t temp_bytes, const uint32_t* keys, uint32_t* scratch,
                      uint32_t n, uint32_t* out, int* d_num, cudaStream_t stream);

// out[k] = keys[idx[k]].
void launchGatherKeys(const uint32_t* keys, const uint32_t* idx, uint32_t n, uint32_t* out,
                      cudaStream_t stream);
// inv[perm[k]] = k for k < n.
void launchInvert(const uint32_t* perm, uint32_t n, uint32_t* inv, cudaStream_t stream);
// idx[k] = inv[idx[k]] (in place); with idx == nullptr, out[k] = inv[base + k].
void launchRemap(uint32_t* idx, uint32_t n, const uint32_t* inv, cudaStream_t stream);
void launchRemapRange(uint32_t base, uint32_t n, const uint32_t* inv, uint32_t* out,
                      cudaStream_t stream);

// The owned particles sorted while the ghost records were in flight (CudaBackend::sortOwned), then
// the ghosts sorted on their own, merged (countBelow of halo_select.cuh): owned particle t
// (sorted, keys own_keys, ids own_ids) and ghost ghost_perm[j] (the j-th in (key, id) order;
// ghost_keys sorted, ids ghost_ids[ghost_perm[j]]) get their places in the order of both;
// perm[d] = the index of the particle at place d, owned first (n_own + g for ghost g), and
// keys[d] its key.
void launchMergeOrder(const uint32_t* own_keys, const uint32_t* own_ids, uint32_t n_own,
                      const uint32_t* ghost_keys, const uint32_t* ghost_perm,
                      const uint32_t* ghost_ids, uint32_t n_ghost, uint32_t* perm, uint32_t* keys,
                      cudaStream_t stream);

// Refresh words: out[k * w + c] = base[idx[k] * w + c] (gather) / base[idx[k] * w + c] =
// in[k * w + c] (scatter), c < w.
void launchGatherWords(const uint32_t* base, int w, const uint32_t* idx, uint32_t n,
                       uint32_t* out, cudaStream_t stream);
void launchScatterWords(uint32_t* base, int w, const uint32_t* idx, uint32_t n,
                        const uint32_t* in, cudaStream_t stream);

// Split passes (backend.h, Pieces): flag[p] = piece p holds one of idx[0 .. n) (flags zeroed
// by the caller; pieceOfIndex of halo_select.cuh), and the pieces listed in order[0 .. m) copied
// into out_start / out_count / out_block (piece arrays of the same layout).
void launchMarkPieces(const uint32_t* piece_start, uint32_t num_pieces, const uint32_t* idx,
                      uint32_t n, uint8_t* flag, cudaStream_t stream);
void launchGatherPieces(const uint32_t* order, uint32_t m, const uint32_t* piece_start,
                        const uint32_t* piece_count, const uint32_t* piece_block,
                        uint32_t* out_start, uint32_t* out_count, uint32_t* out_block,
                        cudaStream_t stream);
// The pieces that hold no export: border[p] (in: the exporting flags from launchMarkPieces,
// out: some ghost can reach the piece) and interior[p] (no ghost can: neighbourRankSpan of the
// piece's block finds no other rank; none when num_ranks == 1).
void launchClassifyPieces(const uint32_t* piece_block, const uint32_t* block_keys,
                          uint32_t num_pieces, int block_shift, const uint64_t* split,
                          int num_ranks, int me, uint8_t* border, uint8_t* interior,
                          cudaStream_t stream);

}  // namespace sph
