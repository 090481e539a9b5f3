// CUDA backend, distribution stages (backend.h; the order is src/dist/domain.h's): owners,
// migrants, the halo, ghosts, the compacting sort's lists and the ghost refreshes, on the device;
// only packed records, refresh words, block lists and counts cross PCIe (pinned staging).
#include "backend/cuda/cuda_backend.h"

#include <fmt/format.h>

#include "core/log.h"

namespace sph {

std::size_t CudaBackend::assignOwners(const std::vector<uint64_t>& split, int me) {
  ensureDist();
  beginStage("distribution");
  const int P = int(split.size()) - 1;
  m_dist.num_ranks = P;
  m_dist.me = me;
  growDevice(m_dist.split, m_dist.split_cap, split.size(), false, 0);
  CUDA_CHECK(cudaMemcpyAsync(m_dist.split, split.data(), split.size() * sizeof(split[0]),
                             cudaMemcpyHostToDevice, m_stream));
  m_xfer["control"] += split.size() * sizeof(split[0]);
  const uint32_t n = uint32_t(m_n);
  const std::size_t ghosts = m_dist.n_imp_fluid + m_dist.n_imp_wall;
  launchComputeKeys(m_pos[m_cur], m_dist.keys, m_dist.scratch, n, m_phys.grid, m_stream);
  // The removed count (domain.outflow = "remove") in ints[2]; read with the migrant count.
  if (m_phys.outflow_remove) CUDA_CHECK(cudaMemsetAsync(m_dist.ints + 2, 0, sizeof(int), m_stream));
  launchAssignOwners(m_pos[m_cur], m_vel[m_cur], m_id[m_cur], m_dist.keys, n, m_dist.split, P, me,
                     m_phys, m_dist.live, m_dist.flag, m_dist.ints + 2, m_stream);
  debugSync();
  m_dist.n_mig = m_dist.n_removed = 0;
  if (n > 0) {  // the migrant and removed counts in one read
    selectInto(nullptr, m_dist.flag, n, m_dist.idx, m_dist.ints + 3);
    const int* c = readInts(2, 2);
    m_dist.n_mig = std::size_t(c[1]);
    m_dist.n_removed = m_phys.outflow_remove ? std::size_t(c[0]) : 0;
    m_xfer["control"] += 2 * sizeof(int);
  }
  m_dist.n_owned = m_n - ghosts - m_dist.n_mig - m_dist.n_removed;
  m_dist.n_imp_fluid = m_dist.n_imp_wall = 0;
  m_dist.n_exp_fluid = m_dist.n_exp_wall = 0;
  m_dist.n_cand = 0;
  m_dist.owned_sorted = false;
  endStage();
  return m_dist.n_mig;
}

const ParticleRecord* CudaBackend::packMigrants() {
  beginStage("distribution");
  const ParticleRecord* h =
      packRecords(m_dist.idx, m_dist.n_mig, m_dist.split, m_dist.num_ranks, "migrants");
  endStage();
  return h;
}

void CudaBackend::appendOwned(const ParticleRecord* r, std::size_t n) {
  beginStage("distribution");
  appendRecords(r, n, 0u, "migrants");
  m_dist.n_owned += n;
  endStage();
}

void CudaBackend::ownedSortKeys(std::vector<uint64_t>& out, std::vector<uint8_t>& wall) {
  const std::vector<uint32_t> keys = fetch(m_dist.keys, m_n), ids = fetch(m_id[m_cur], m_n);
  std::vector<uint8_t> live(m_n);
  std::vector<float4> vel(m_n);
  if (m_n > 0) {
    CUDA_CHECK(cudaMemcpyAsync(live.data(), m_dist.live, m_n, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaMemcpyAsync(vel.data(), m_vel[m_cur], m_n * sizeof(float4),
                               cudaMemcpyDeviceToHost, m_stream));
    syncStream();
  }
  m_xfer["control"] += m_n * (9 + sizeof(float4));
  out.clear();
  wall.clear();
  for (std::size_t i = 0; i < m_n; ++i)
    if (live[i]) {
      out.push_back(sortKeyHD(keys[i], ids[i]));
      wall.push_back(baseKind(floatToBits(vel[i].w)) != kFluid);
    }
}

std::size_t CudaBackend::haloCandidates(int* lo, int* hi) {
  beginStage("distribution");
  const uint32_t n = uint32_t(m_n);
  const int init[2] = {m_dist.num_ranks, -1};
  CUDA_CHECK(cudaMemcpyAsync(m_dist.ints, init, sizeof init, cudaMemcpyHostToDevice, m_stream));
  launchHaloCandidates(m_dist.keys, m_dist.live, n, m_phys.grid.block_shift, m_dist.split,
                       m_dist.num_ranks, m_dist.me, m_dist.flag, m_dist.ints, m_stream);
  debugSync();
  // The candidate count (ints[3]) and the rank span (ints[0..1]) in one read.
  if (n > 0) selectInto(nullptr, m_dist.flag, n, m_dist.cand, m_dist.ints + 3);
  else CUDA_CHECK(cudaMemsetAsync(m_dist.ints + 3, 0, sizeof(int), m_stream));
  const int* span = readInts(0, 4);
  m_xfer["control"] += 4 * sizeof(int);
  m_dist.n_cand = std::size_t(span[3]);
  *lo = m_dist.n_cand > 0 ? span[0] : -1;
  *hi = m_dist.n_cand > 0 ? span[1] : -1;
  endStage();
  return m_dist.n_cand;
}

void CudaBackend::facingBlocks(int peer, std::vector<uint32_t>& blocks) {
  blocks.clear();
  const uint32_t nc = uint32_t(m_dist.n_cand);
  if (nc == 0) return;
  beginStage("distribution");
  launchFacingFlags(m_dist.cand, nc, m_dist.keys, m_phys.grid.block_shift, m_dist.split,
                    m_dist.num_ranks, peer, m_dist.cand_block, m_dist.flag2, m_stream);
  debugSync();
  const uint32_t m = uint32_t(selectCount(m_dist.cand_block, m_dist.flag2, nc, m_dist.sel));
  if (m > 0) {
    ensureTemp(uniqueTempBytes(m));
    launchSortUnique(m_temp, m_temp_bytes, m_dist.sel, m_dist.scratch, m, m_dist.cand_block,
                     &m_scalars->num_selected, m_stream);
    debugSync();
    const int u = readScalar(&m_scalars->num_selected);
    uint32_t* h = staging<uint32_t>(6, std::size_t(u));
    CUDA_CHECK(cudaMemcpyAsync(h, m_dist.cand_block, std::size_t(u) * sizeof(uint32_t),
                               cudaMemcpyDeviceToHost, m_stream));
    syncStream();
    m_xfer["control"] += std::size_t(u) * sizeof(uint32_t);
    blocks.assign(h, h + u);
  }
  endStage();
}

std::pair<std::size_t, std::size_t> CudaBackend::selectExports(
    const std::vector<uint32_t>& peer_blocks) {
  const uint32_t nc = uint32_t(m_dist.n_cand);
  const std::size_t nb = peer_blocks.size();
  if (nc == 0 || nb == 0) return {0, 0};
  beginStage("distribution");
  growDevice(m_dist.blocks, m_dist.blocks_cap, nb, false, 0);
  uint32_t* h = staging<uint32_t>(6, nb);
  std::memcpy(h, peer_blocks.data(), nb * sizeof(uint32_t));
  CUDA_CHECK(cudaMemcpyAsync(m_dist.blocks, h, nb * sizeof(uint32_t), cudaMemcpyHostToDevice,
                             m_stream));
  m_xfer["control"] += nb * sizeof(uint32_t);
  launchTouchFlags(m_dist.cand, nc, m_dist.keys, m_vel[m_cur], m_phys.grid.block_shift,
                   m_dist.blocks, int(nb), m_dist.flag, m_dist.flag2, m_stream);
  debugSync();
  growDevice(m_dist.exp_fluid, m_dist.exp_fluid_cap, m_dist.n_exp_fluid + nc, true,
             m_dist.n_exp_fluid);
  growDevice(m_dist.exp_wall, m_dist.exp_wall_cap, m_dist.n_exp_wall + nc, true,
             m_dist.n_exp_wall);
  // Both lists' counts (ints[4..5]) in one read.
  selectInto(m_dist.cand, m_dist.flag, nc, m_dist.exp_fluid + m_dist.n_exp_fluid, m_dist.ints + 4);
  selectInto(m_dist.cand, m_dist.flag2, nc, m_dist.exp_wall + m_dist.n_exp_wall, m_dist.ints + 5);
  const int* c = readInts(4, 2);
  m_xfer["control"] += 2 * sizeof(int);
  const std::size_t f = std::size_t(c[0]), w = std::size_t(c[1]);
  m_dist.n_exp_fluid += f;
  m_dist.n_exp_wall += w;
  endStage();
  return {f, w};
}

const ParticleRecord* CudaBackend::packExports() {
  beginStage("distribution");
  const std::size_t nf = m_dist.n_exp_fluid, nw = m_dist.n_exp_wall;
  growDevice(m_dist.rec, m_dist.rec_cap, nf + nw, false, 0);
  launchPackRecords(particles(m_cur), m_dist.keys, m_dist.exp_fluid, uint32_t(nf), nullptr, 0,
                    m_dist.rec, m_stream);
  launchPackRecords(particles(m_cur), m_dist.keys, m_dist.exp_wall, uint32_t(nw), nullptr, 0,
                    m_dist.rec + nf, m_stream);
  debugSync();
  const ParticleRecord* out = downloadRecords(nf + nw, "ghosts");
  endStage();
  return out;
}

void CudaBackend::appendGhosts(const ParticleRecord* r, std::size_t n_fluid, std::size_t n_wall) {
  beginStage("distribution");
  m_dist.ghost_base = m_n;
  appendRecords(r, n_fluid + n_wall, kGhostFlag, "ghosts");
  m_dist.n_imp_fluid = n_fluid;
  m_dist.n_imp_wall = n_wall;
  growDevice(m_dist.imp, m_dist.imp_cap, n_fluid + n_wall, false, 0);
  endStage();
}

const uint32_t* CudaBackend::packRefresh(HaloField f, std::size_t* words) {
  // Gathered on m_stream after the pass that wrote the values; copied out on the copy stream,
  // so that kernels queued next on m_stream (the rest of a split pass) run meanwhile.
  beginStage("halo refresh");
  const bool wall = f == HaloField::kWallRhoP;
  const std::size_t n = wall ? m_dist.n_exp_wall : m_dist.n_exp_fluid;
  const int w = haloFieldWords(f);
  *words = n * std::size_t(w);
  uint32_t* h = staging<uint32_t>(5, *words);
  if (n > 0) {
    growDevice(m_dist.words, m_dist.words_cap, *words, false, 0);
    launchGatherWords(refreshBase(f), w, wall ? m_dist.exp_wall : m_dist.exp_fluid,
                      uint32_t(n), m_dist.words, m_stream);
    debugSync();
    CUDA_CHECK(cudaEventRecord(m_dist.packed, m_stream));
    CUDA_CHECK(cudaStreamWaitEvent(m_dist.copy, m_dist.packed, 0));
    CUDA_CHECK(cudaMemcpyAsync(h, m_dist.words, *words * 4, cudaMemcpyDeviceToHost,
                               m_dist.copy));
    m_xfer["refresh"] += *words * 4;
  }
  endStage();
  return h;
}

ParticleRecord* CudaBackend::recordInbox(std::size_t n) { return staging<ParticleRecord>(4, n); }

uint32_t* CudaBackend::refreshInbox(std::size_t words) {
  refreshPacked();  // the last copy in from this buffer is done
  return staging<uint32_t>(7, words);
}

void CudaBackend::refreshPacked() {
  if (m_dist.copy) {
    ++m_syncs;
    CUDA_CHECK(cudaStreamSynchronize(m_dist.copy));
  }
}

void CudaBackend::unpackRefresh(HaloField f, const uint32_t* in, std::size_t words) {
  // Copied in and scattered on the copy stream; m_stream waits for it (an event), so the next
  // pass sees the ghosts' values and the host does not wait.
  const bool wall = f == HaloField::kWallRhoP;
  const std::size_t n = wall ? m_dist.n_imp_wall : m_dist.n_imp_fluid;
  const int w = haloFieldWords(f);
  if (words != n * std::size_t(w))
    throw std::logic_error("cuda backend: refresh of " + std::to_string(words) + " words for " +
                           std::to_string(n) + " ghosts");
  if (n == 0) return;
  beginStage("halo refresh");
  uint32_t* h = staging<uint32_t>(7, words);
  if (h != in) {  // not received in refreshInbox(), which waited for the last copy in
    refreshPacked();  // the last copy in is done: its staging and device words are free again
    std::memcpy(h, in, words * 4);
  }
  growDevice(m_dist.words_in, m_dist.words_in_cap, words, false, 0);
  CUDA_CHECK(cudaMemcpyAsync(m_dist.words_in, h, words * 4, cudaMemcpyHostToDevice,
                             m_dist.copy));
  m_xfer["refresh"] += words * 4;
  launchScatterWords(refreshBase(f), w, m_dist.imp + (wall ? m_dist.n_imp_fluid : 0),
                     uint32_t(n), m_dist.words_in, m_dist.copy);
  CUDA_CHECK(cudaEventRecord(m_dist.unpacked, m_dist.copy));
  CUDA_CHECK(cudaStreamWaitEvent(m_stream, m_dist.unpacked, 0));
  debugSync();
  endStage();
}

CudaBackend::PieceView CudaBackend::pieces(Pieces part) const {
  // Without a split (one rank, or before the first compacting sort) no piece holds an export
  // and none is interior.
  PieceView v{neighbours(), uint32_t(m_num_pieces)};
  if (part == Pieces::kAll) return v;
  if (!m_dist.pieces_split) {
    if (part == Pieces::kExporting || part == Pieces::kInterior) v.count = 0;
    return v;
  }
  // The piece arrays: [exporting | border | interior] (partitionPieces; before the merge those
  // of the owned particles, ownedInteriorPieces).
  std::size_t first = 0, count = 0;
  switch (part) {
    case Pieces::kExporting: count = m_dist.n_exp_pieces; break;
    case Pieces::kRest:
      first = m_dist.n_exp_pieces;
      count = m_dist.n_border_pieces + m_dist.n_interior_pieces;
      break;
    case Pieces::kBorderRest:
      first = m_dist.n_exp_pieces;
      count = m_dist.n_border_pieces;
      break;
    case Pieces::kInterior:
      first = m_dist.interior_first;
      count = m_dist.n_interior_pieces;
      break;
    case Pieces::kAll: break;
  }
  v.nb.piece_start = m_dist.pc_start + first;
  v.nb.piece_count = m_dist.pc_count + first;
  v.nb.piece_block = m_dist.pc_block + first;
  v.count = uint32_t(count);
  return v;
}

void CudaBackend::partitionPieces() {
  // Three runs of piece arrays, each in piece order: the pieces holding an export of either
  // list (pieceOfIndex), the other pieces a ghost can reach, and the interior ones
  // (launchClassifyPieces); the block list stays as it is. The three counts are read together.
  const uint32_t np = uint32_t(m_num_pieces);
  m_dist.pieces_split = true;
  m_dist.n_exp_pieces = m_dist.n_border_pieces = m_dist.n_interior_pieces = 0;
  m_dist.interior_first = 0;
  if (np == 0) return;
  beginStage("blocks");
  growDevice(m_dist.pc_start, m_dist.pc_start_cap, np, false, 0);
  growDevice(m_dist.pc_count, m_dist.pc_count_cap, np, false, 0);
  growDevice(m_dist.pc_block, m_dist.pc_block_cap, np, false, 0);
  CUDA_CHECK(cudaMemsetAsync(m_dist.flag, 0, np, m_stream));
  launchMarkPieces(pieceStart(), np, m_dist.exp_fluid, uint32_t(m_dist.n_exp_fluid), m_dist.flag,
                   m_stream);
  launchMarkPieces(pieceStart(), np, m_dist.exp_wall, uint32_t(m_dist.n_exp_wall), m_dist.flag,
                   m_stream);
  debugSync();
  // Lists after the sort: sel (exporting), idx (border) and scratch (interior) are free.
  selectInto(nullptr, m_dist.flag, np, m_dist.sel, m_dist.ints + 3);
  launchClassifyPieces(pieceBlock(), blockKeys(), np, m_phys.grid.block_shift, m_dist.split,
                       m_dist.num_ranks, m_dist.me, m_dist.flag, m_dist.flag2, m_stream);
  debugSync();
  selectInto(nullptr, m_dist.flag, np, m_dist.idx, m_dist.ints + 4);
  selectInto(nullptr, m_dist.flag2, np, m_dist.scratch, m_dist.ints + 5);
  const int* c = readInts(3, 3);
  const uint32_t ne = uint32_t(c[0]), nb = uint32_t(c[1]), ni = uint32_t(c[2]);
  if (ne + nb + ni != np)
    throw std::logic_error("cuda backend: " + std::to_string(np) + " pieces split into " +
                           std::to_string(ne) + " exporting, " + std::to_string(nb) +
                           " border and " + std::to_string(ni) + " interior");
  launchGatherPieces(m_dist.sel, ne, pieceStart(), pieceCount(), pieceBlock(), m_dist.pc_start,
                     m_dist.pc_count, m_dist.pc_block, m_stream);
  launchGatherPieces(m_dist.idx, nb, pieceStart(), pieceCount(), pieceBlock(),
                     m_dist.pc_start + ne, m_dist.pc_count + ne, m_dist.pc_block + ne, m_stream);
  launchGatherPieces(m_dist.scratch, ni, pieceStart(), pieceCount(), pieceBlock(),
                     m_dist.pc_start + ne + nb, m_dist.pc_count + ne + nb,
                     m_dist.pc_block + ne + nb, m_stream);
  debugSync();
  m_dist.n_exp_pieces = ne;
  m_dist.n_border_pieces = nb;
  m_dist.n_interior_pieces = ni;
  m_dist.interior_first = ne + nb;
  endStage();
}

void CudaBackend::ownedInteriorPieces() {
  if (m_dist.owned_blocks) return;
  // The block list of the owned particles [0, n_owned) in the memory the merge's sort reuses
  // afterwards (stream order: the interior pass has read it by then), split as after the merge:
  // the export lists are at the owned particles' sorted indices already (sortOwned).
  buildBlocks(uint32_t(m_n));
  partitionPieces();
  m_dist.owned_blocks = true;
}

void CudaBackend::ensureDist() {
  if (m_dist.keys && m_dist.cap >= m_cap) return;
  const std::size_t keep = m_dist.keys ? m_n : 0;
  std::size_t c = m_dist.cap;
  growDevice(m_dist.keys, c, m_cap, true, keep);
  c = m_dist.cap;
  growDevice(m_dist.live, c, m_cap, true, keep);
  for (uint8_t** f : {&m_dist.flag, &m_dist.flag2}) {
    c = m_dist.cap;
    growDevice(*f, c, m_cap, false, 0);
  }
  for (uint32_t** l : {&m_dist.idx, &m_dist.cand, &m_dist.cand_block, &m_dist.sel,
                       &m_dist.scratch, &m_dist.inv}) {
    c = m_dist.cap;
    growDevice(*l, c, m_cap, false, 0);
  }
  m_dist.cap = c;
  if (!m_dist.ints) {
    m_dist.ints = alloc<int>(8);
    CUDA_CHECK(cudaMallocHost(&m_dist.h_ints, 8 * sizeof(int)));
  }
  if (!m_dist.copy) {
    CUDA_CHECK(cudaStreamCreateWithFlags(&m_dist.copy, cudaStreamNonBlocking));
    CUDA_CHECK(cudaEventCreateWithFlags(&m_dist.packed, cudaEventDisableTiming));
    CUDA_CHECK(cudaEventCreateWithFlags(&m_dist.unpacked, cudaEventDisableTiming));
  }
}

void CudaBackend::reserveParticles(std::size_t need) {
  if (need <= m_cap) return;
  if (need >= (std::size_t(1) << 31))
    throw std::runtime_error("CUDA backend: " + std::to_string(need) +
                             " particles; at most 2^31 - 1 per device (32-bit sorted indices)");
  syncStream();
  // Geometric growth (1.5x): a growing particle count (emitters, migrants) reallocates
  // O(log n) times, never every step.
  const std::size_t c = std::max(need, m_cap * 3 / 2);
  const std::size_t bytes_before = m_alloc_bytes;
  float4 *pos = alloc<float4>(c), *vel = alloc<float4>(c);
  float2* rhop = alloc<float2>(c);
  uint32_t* id = alloc<uint32_t>(c);
  CUDA_CHECK(cudaMemcpyAsync(pos, m_pos[m_cur], m_n * sizeof(float4), cudaMemcpyDeviceToDevice, m_stream));
  CUDA_CHECK(cudaMemcpyAsync(vel, m_vel[m_cur], m_n * sizeof(float4), cudaMemcpyDeviceToDevice, m_stream));
  CUDA_CHECK(cudaMemcpyAsync(rhop, m_rhop[m_cur], m_n * sizeof(float2), cudaMemcpyDeviceToDevice, m_stream));
  CUDA_CHECK(cudaMemcpyAsync(id, m_id[m_cur], m_n * sizeof(uint32_t), cudaMemcpyDeviceToDevice, m_stream));
  syncStream();
  const std::size_t old = m_cap;
  releaseParticleBuffers(old);
  m_cap = c;
  m_pos[0] = pos, m_vel[0] = vel, m_rhop[0] = rhop, m_id[0] = id;
  m_pos[1] = alloc<float4>(c), m_vel[1] = alloc<float4>(c);
  m_rhop[1] = alloc<float2>(c), m_id[1] = alloc<uint32_t>(c);
  for (int b = 0; b < 2; ++b) {
    m_keys[b] = alloc<uint32_t>(c + 1);
    m_vals[b] = alloc<uint32_t>(c + 1);
  }
  m_cur = 0;
  m_key_sel = m_val_sel = 0;
  m_blocks_valid = false;
  ensureTemp(std::max({sortTempBytes(uint32_t(c), kKeyBits), blocksTempBytes(uint32_t(c)),
                       compactTempBytes(uint32_t(c)), selectTempBytes(uint32_t(c))}));
  ensurePredictor();
  ensureDist();
  logInfo(fmt::format("CUDA backend: particle capacity grown from {} to {} ({} particles needed; "
                      "device memory {:.1f} -> {:.1f} MiB)",
                      old, c, need, double(bytes_before) / 1048576.0,
                      double(m_alloc_bytes) / 1048576.0));
}

std::size_t CudaBackend::selectCount(const uint32_t* in, const uint8_t* flags, uint32_t n, uint32_t* out) {
  ensureTemp(selectTempBytes(n));
  launchSelectFlagged(m_temp, m_temp_bytes, in, flags, n, out, &m_scalars->num_selected,
                      m_stream);
  debugSync();
  return std::size_t(readScalar(&m_scalars->num_selected));
}

const ParticleRecord* CudaBackend::packRecords(const uint32_t* idx, std::size_t n,
                                  const uint64_t* split, int num_ranks,
                                  const char* part) {
  growDevice(m_dist.rec, m_dist.rec_cap, n, false, 0);
  launchPackRecords(particles(m_cur), m_dist.keys, idx, uint32_t(n), split, num_ranks,
                    m_dist.rec, m_stream);
  debugSync();
  return downloadRecords(n, part);
}

const ParticleRecord* CudaBackend::downloadRecords(std::size_t n, const char* part) {
  ParticleRecord* h = staging<ParticleRecord>(3, n);
  if (n > 0) {
    CUDA_CHECK(cudaMemcpyAsync(h, m_dist.rec, n * sizeof(ParticleRecord),
                               cudaMemcpyDeviceToHost, m_stream));
    syncStream();
    m_xfer[part] += n * sizeof(ParticleRecord);
  }
  return h;
}

void CudaBackend::appendRecords(const ParticleRecord* r, std::size_t n, uint32_t kind_or, const char* part) {
  if (n == 0) return;
  reserveParticles(m_n + n);
  ParticleRecord* h = staging<ParticleRecord>(4, n);
  if (h != r) std::memcpy(h, r, n * sizeof(ParticleRecord));  // not received in the inbox
  growDevice(m_dist.rec, m_dist.rec_cap, n, false, 0);
  CUDA_CHECK(cudaMemcpyAsync(m_dist.rec, h, n * sizeof(ParticleRecord), cudaMemcpyHostToDevice,
                             m_stream));
  m_xfer[part] += n * sizeof(ParticleRecord);
  launchUnpackRecords(m_dist.rec, uint32_t(n), particles(m_cur), uint32_t(m_n), kind_or,
                      m_dist.live, m_stream);
  launchComputeKeys(m_pos[m_cur] + m_n, m_dist.keys + m_n, m_dist.scratch, uint32_t(n),
                    m_phys.grid, m_stream);
  debugSync();
  syncStream();  // the staging buffer is reused next
  m_n += n;
}

uint32_t* CudaBackend::refreshBase(HaloField f) {
  if (f == HaloField::kFluidPredicted) {
    requirePredictor("the predicted-position refresh");
    return reinterpret_cast<uint32_t*>(m_xstar);
  }
  if (f == HaloField::kFluidPosition) return reinterpret_cast<uint32_t*>(m_pos[m_cur]);
  return reinterpret_cast<uint32_t*>(m_rhop[m_cur]);
}

}  // namespace sph
