// Private to the CUDA backend (src/backend/cuda/*.cpp); the rest of sph sees backend.h only.
// The class is split by phase: cuda_backend.cpp (upload/download, sort and block list, the
// passes, PCISPH, surface, timing) and cuda_distribution.cpp (the distribution stages).
// CUDA backend: the paper's kernels (Goswami et al. 2010, Figure 4) behind the Backend
// interface. Owns every device buffer (plain cudaMalloc, counted in memoryBytes) and one
// stream. Device layout per particle, 104 bytes with every buffer doubled for ping-pong:
//   pos  float4 (x, y, z, mass)          x2   32 B
//   vel  float4 (vx, vy, vz, kind bits)  x2   32 B
//   rhop float2 (rho, p)                 x2   16 B
//   id   uint32                          x2    8 B
//   keys uint32, vals uint32             x2   16 B   (cub::DoubleBuffer of the radix sort)
// Memory the sort no longer needs holds the neighbour structure (paper 3.2):
//   block_keys  -> the alternate key buffer        block_start -> value buffer 0
//   block counts (scratch) -> value buffer 1       pieces B'   -> the alternate pos buffer
//   accelerations -> the alternate vel buffer      surface flags/output -> alternate rhop
// so after buildNeighbours nothing else is allocated per step. With the continuity equation
// (sph.density = "continuity") the fluid density pass reads the densities of before it from
// the alternate rhop buffer. Density runs as the CPU's two
// passes: fluid density + Tait pressure, then the wall pressure of boundary particles.
// Ghost particles (MPI halo) are neighbours only. The distribution stages (backend.h) run on the
// device over buffers allocated only when used (m_dist: keys, flags, candidate, export and import
// lists, records); only packed records, refresh words, block lists and counts cross PCIe, through
// the pinned staging buffers, and every such copy is counted by part (transferBytes()).
// PCISPH (setPredictorEnabled) adds two float4 arrays, 32 B per particle: the predicted
// positions (x*, mass) and the non-pressure accelerations of the step.
// Probe samples (sampleProbes, cuda_probes.cpp) run one kernel over the particles and copy back
// only their words and point-probe terms (counted as transferBytes()["probes"]).
#pragma once

#include <cuda_runtime.h>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>
#include "backend/backend.h"
#include "blocks.cuh"
#include "cuda_check.cuh"
#include "density.cuh"
#include "density_rate.cuh"
#include "forces.cuh"
#include "distribution.cuh"
#include "halo_select.cuh"
#include "pcisph_launch.cuh"
#include "sort_keys.cuh"
#include "surface.cuh"

namespace sph {

inline float bitsToFloat(uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}
inline uint32_t floatToBits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

class CudaBackend final : public Backend {
 public:
  explicit CudaBackend(const BackendOptions& opt) : m_opt(opt) {
    if (opt.max_block_particles < 1 || opt.max_block_particles > 1024)
      throw std::invalid_argument("CUDA backend: max_block_particles (N) must be in [1, 1024], got " +
                                  std::to_string(opt.max_block_particles));
    CUDA_CHECK(cudaSetDevice(opt.device));
    CUDA_CHECK(cudaStreamCreateWithFlags(&m_stream, cudaStreamNonBlocking));
    fillMortonTables(m_tables);
    uploadMortonTables(m_tables);
    m_scalars = alloc<DeviceScalars>(1);
    CUDA_CHECK(cudaMemsetAsync(m_scalars, 0, sizeof(DeviceScalars), m_stream));
    CUDA_CHECK(cudaMallocHost(&m_h_scalar, sizeof(int)));
  }

  ~CudaBackend() override {
    for (auto& e : m_event_pool) {
      cudaEventDestroy(e.first);
      cudaEventDestroy(e.second);
    }
    for (auto& p : m_pending) {
      cudaEventDestroy(p.events.first);
      cudaEventDestroy(p.events.second);
    }
    for (void* p : m_allocs) cudaFree(p);
    for (void* p : m_stage)
      if (p) cudaFreeHost(p);
    if (m_dist.packed) cudaEventDestroy(m_dist.packed);
    if (m_dist.unpacked) cudaEventDestroy(m_dist.unpacked);
    if (m_dist.copy) cudaStreamDestroy(m_dist.copy);
    if (m_dist.h_ints) cudaFreeHost(m_dist.h_ints);
    if (m_h_scalar) cudaFreeHost(m_h_scalar);
    if (m_stream) cudaStreamDestroy(m_stream);
  }

  std::string name() const override { return "cuda"; }

  void setParams(const PhysicsParams& phys, const SurfaceParams& surf) override {
    m_phys = phys;
    m_surf = surf;
    m_end_bit = keyEndBit(m_tables, phys.grid, phys.domain_max);
  }

  // Pinned host staging, reused across calls (uploads, downloads, halo refreshes): transfers from
  // pageable memory go through a driver bounce buffer and cannot overlap.
  template <class T>
  T* staging(int which, std::size_t n) {
    std::size_t bytes = n * sizeof(T);
    if (bytes > m_stage_bytes[which]) {
      if (m_stage[which]) CUDA_CHECK(cudaFreeHost(m_stage[which]));
      m_stage[which] = nullptr;
      bytes = std::max(bytes, m_stage_bytes[which] * 3 / 2);
      CUDA_CHECK(cudaMallocHost(&m_stage[which], bytes));
      m_stage_bytes[which] = bytes;
    }
    return static_cast<T*>(m_stage[which]);
  }

  void upload(const ParticleStore& s) override;
  void download(ParticleStore& s) override;
  std::size_t size() const override { return m_n; }

  void buildNeighbours() override { sortAndBlocks(false); }

  // Keys, the (key, id) sort and the gather, then the block list. With compact, only the live
  // particles (distribution stages: owned + received, keys already in m_dist.keys) are sorted,
  // and the export and ghost lists are moved to the sorted indices; after sortOwned only the
  // ghosts are sorted and merged in (mergeGhosts).
  void sortAndBlocks(bool compact);
  void mergeGhosts();
  // (m_keys, m_vals)[sel] of n particles sorted by (key, id), ids[v] the id of value v; the
  // permutation is then in m_vals[m_val_sel].
  void sortByKeyAndId(uint32_t n, const uint32_t* ids);
  // Every particle array through perm (n > 0) into the other buffers, which become current.
  void gatherParticles(const uint32_t* perm, uint32_t n);

  void computeFluidDensity(Pieces part) override {
    // The continuity density reads the neighbours' densities of before the pass from the
    // alternate rhop buffer (free between the sort and the next one); it has no interior part
    // (that would run on the owned-only order, which the merge then changes).
    const bool continuity = continuityDensity(m_phys.density_rate);
    if (continuity && part == Pieces::kInterior)
      throw std::logic_error("cuda backend: the continuity density has no interior pass");
    if (part == Pieces::kInterior && m_dist.owned_sorted) ownedInteriorPieces();
    beginStage("density");
    const PieceView v = pieces(part);
    if (continuity && (part == Pieces::kAll || part == Pieces::kExporting) && m_n > 0)
      CUDA_CHECK(cudaMemcpyAsync(m_rhop[1 - m_cur], m_rhop[m_cur], m_n * sizeof(float2),
                                 cudaMemcpyDeviceToDevice, m_stream));
    launchFluidDensity(particles(m_cur), v.nb, v.count, pairThreads(), m_phys, m_stream, tpp(),
                       continuity ? m_rhop[1 - m_cur] : nullptr, densityStep());
    debugSync();
    endStage();
  }
  void computeWallPressure(Pieces part) override {
    if (part == Pieces::kInterior && m_dist.owned_sorted) ownedInteriorPieces();
    beginStage("density");
    const PieceView v = pieces(part);
    launchWallPressure(particles(m_cur), v.nb, v.count, pairThreads(), m_phys, m_stream, tpp());
    debugSync();
    endStage();
  }

  StepStatus computeForces() override;

  // ---- PCISPH stages (pcisph_launch.cuh) ---------------------------------------------------
  void setPredictorEnabled(bool on) override {
    m_predictor = on;
    ensurePredictor();
  }
  StepStatus computeNonPressureForces() override;
  void predict(float dt) override;
  float predictedDensity(const PcisphParams& q) override;
  StepStatus pressureForces() override;
  StepStatus integrate(float dt) override;
  std::vector<uint32_t> surfaceParticles() override;
  bool deviceSurface(DeviceSurface& v) override;
  ProbePartial sampleProbes(const ProbeQuery& q) override;  // cuda_probes.cpp
  BlockList blockList() override;
  NeighbourStats neighbourStats() override;
  std::size_t memoryBytes() const override { return m_alloc_bytes; }

  std::map<std::string, double> stageTimesMs() const override {
    resolveTimes();
    return m_times;
  }
  void resetStageTimes() override {
    resolveTimes();
    m_times.clear();
  }

 private:
  // ---- allocation --------------------------------------------------------------------------
  template <class T>
  T* alloc(std::size_t count) {
    void* p = nullptr;
    const std::size_t bytes = std::max<std::size_t>(count, 1) * sizeof(T);
    CUDA_CHECK(cudaMalloc(&p, bytes));
    m_allocs.push_back(p);
    m_alloc_bytes += bytes;
    return static_cast<T*>(p);
  }
  void release(void* p, std::size_t bytes) {
    if (!p) return;
    CUDA_CHECK(cudaFree(p));
    m_allocs.erase(std::find(m_allocs.begin(), m_allocs.end(), p));
    m_alloc_bytes -= bytes;
  }

  // Frees both copies of every particle array and the sort buffers, `old` particles each.
  void releaseParticleBuffers(std::size_t old);

  // Particle buffers for `n` particles; grows only (no allocation in the step loop).
  void ensureCapacity(std::size_t n);

  // PCISPH arrays at the particle capacity, allocated only while the predictor is enabled.
  void ensurePredictor();
  // sph.shifting = "fickian": the buffer of the force pass's concentration gradients (float4
  // per particle, allocated on first use, grown with the particles), which the next integrate
  // reads; nullptr when shifting is off.
  float4* shiftBuffer();
  void requirePredictor(const char* what) const {
    if (!m_predictor)
      throw std::logic_error(std::string("cuda backend: ") + what +
                             " needs setPredictorEnabled(true) (PCISPH)");
  }
  static StepStatus motionStatus(const DeviceScalars& sc) {
    StepStatus st;
    st.max_speed = std::sqrt(bitsToFloat(sc.vmax2));
    st.max_accel = std::sqrt(bitsToFloat(sc.amax2));
    return st;
  }

  void ensureTemp(std::size_t bytes);

  // ---- views -------------------------------------------------------------------------------
  // Surface flags and compaction into the alternate rhop buffer (valid until the next step);
  // returns the count (one 4-byte read back).
  int extractSurface(const uint32_t*& out_idx);

  DeviceParticles particles(int b) const {
    return DeviceParticles{m_pos[b], m_vel[b], m_rhop[b], m_id[b]};
  }
  uint32_t* blockKeys() const { return m_keys[1 - m_key_sel]; }
  uint32_t* blockStart() const { return m_vals[0]; }
  uint32_t* pieceBase() const { return reinterpret_cast<uint32_t*>(m_pos[1 - m_cur]); }
  uint32_t* pieceStart() const { return pieceBase(); }
  uint32_t* pieceCount() const { return pieceBase() + m_cap; }
  uint32_t* pieceBlock() const { return pieceBase() + 2 * m_cap; }
  float4* acceleration() const { return m_vel[1 - m_cur]; }
  DeviceNeighbours neighbours() const {
    return DeviceNeighbours{blockKeys(), blockStart(), pieceStart(), pieceCount(),
                            pieceBlock(), m_num_blocks, m_phys.grid.block_shift,
                            m_opt.prune_candidates ? 1 : 0};
  }
  // ---- distribution stages (backend.h; the order is src/dist/domain.h's) --------------------
 public:
  std::size_t assignOwners(const std::vector<uint64_t>& split, int me) override;
  const ParticleRecord* packMigrants() override;
  void appendOwned(const ParticleRecord* r, std::size_t n) override;
  void ownedSortKeys(std::vector<uint64_t>& out, std::vector<uint8_t>& wall) override;
  std::size_t ownedCount() const override { return m_dist.n_owned; }
  std::size_t removedCount() const override { return m_dist.n_removed; }

  std::size_t haloCandidates(int* lo, int* hi) override;
  void facingBlocks(int peer, std::vector<uint32_t>& blocks) override;
  void clearExports() override { m_dist.n_exp_fluid = m_dist.n_exp_wall = 0; }

  std::pair<std::size_t, std::size_t> selectExports(
      const std::vector<uint32_t>& peer_blocks) override;
  const ParticleRecord* packExports() override;
  void appendGhosts(const ParticleRecord* r, std::size_t n_fluid, std::size_t n_wall) override;
  void sortParticles() override { sortAndBlocks(true); }
  void sortOwned() override;

  const uint32_t* packRefresh(HaloField f, std::size_t* words) override;
  void refreshPacked() override;
  ParticleRecord* recordInbox(std::size_t n) override;
  uint32_t* refreshInbox(std::size_t words) override;
  bool packsAsync() const override { return true; }
  bool passesBesideHost() const override { return true; }
  std::size_t exportingPieces() const override { return m_dist.n_exp_pieces; }
  std::size_t interiorPieces() const override { return m_dist.n_interior_pieces; }
  std::size_t numPieces() const override { return std::size_t(m_num_pieces); }
  std::uint64_t hostSyncs() const override { return m_syncs; }
  void setPassProgress(std::function<void()> f) override { m_progress = std::move(f); }
  void unpackRefresh(HaloField f, const uint32_t* in, std::size_t words) override;
  std::map<std::string, std::uint64_t> transferBytes() const override { return m_xfer; }

 private:
  // Device buffers of the distribution stages; per-particle ones at m_dist.cap (= m_cap).
  struct DistBuffers {
    std::size_t cap = 0;
    uint32_t* keys = nullptr;        // Morton keys of particles [0, n) before the sort
    uint8_t* live = nullptr;         // owned here after migration, or a ghost received
    uint8_t* flag = nullptr;         // scratch flags (migrants, candidates, fluid exports)
    uint8_t* flag2 = nullptr;        // scratch flags (facing, wall exports)
    uint32_t* idx = nullptr;         // migrant indices
    uint32_t* cand = nullptr;        // halo candidate indices
    uint32_t* cand_block = nullptr;  // their block keys / the facing blocks, sorted, distinct
    uint32_t* sel = nullptr;         // scratch list
    uint32_t* scratch = nullptr;     // scratch list
    uint32_t* inv = nullptr;         // inverse sort permutation
    // Device ints read back together (readInts): 0-1 the halo's rank span, 2 the removed count,
    // 3 the migrant / candidate count, 4-5 the fluid / wall exports to a peer.
    int* ints = nullptr;
    int* h_ints = nullptr;           // their pinned host copy
    uint64_t* split = nullptr;
    std::size_t split_cap = 0;
    int num_ranks = 1, me = 0;
    std::size_t n_mig = 0, n_cand = 0, n_owned = 0;
    std::size_t n_removed = 0;       // fluid outside the domain dropped by the last assignOwners
    uint32_t *exp_fluid = nullptr, *exp_wall = nullptr, *imp = nullptr, *blocks = nullptr;
    std::size_t exp_fluid_cap = 0, exp_wall_cap = 0, imp_cap = 0, blocks_cap = 0;
    std::size_t n_exp_fluid = 0, n_exp_wall = 0;
    std::size_t ghost_base = 0, n_imp_fluid = 0, n_imp_wall = 0;
    // sortOwned ran: particles [0, n_owned) are in (key, id) order with their keys in keys[],
    // the export lists already at those indices; sortAndBlocks merges the ghosts in.
    bool owned_sorted = false;
    // ownedInteriorPieces ran: the block list is the owned particles' (until the merge).
    bool owned_blocks = false;
    ParticleRecord* rec = nullptr;
    std::size_t rec_cap = 0;
    uint32_t* words = nullptr;     // refresh words packed (sent)
    std::size_t words_cap = 0;
    uint32_t* words_in = nullptr;  // refresh words received
    std::size_t words_in_cap = 0;
    // Split passes (Pieces): the pieces holding exports, the other pieces a ghost can reach
    // (border), then the interior ones, as piece arrays; before the merge only the owned
    // particles' interior pieces.
    bool pieces_split = false;
    std::size_t n_exp_pieces = 0, n_border_pieces = 0, n_interior_pieces = 0, interior_first = 0;
    uint32_t *pc_start = nullptr, *pc_count = nullptr, *pc_block = nullptr;
    std::size_t pc_start_cap = 0, pc_count_cap = 0, pc_block_cap = 0;
    // Refresh copies run on their own stream, ordered by events against m_stream.
    cudaStream_t copy = nullptr;
    cudaEvent_t packed = nullptr, unpacked = nullptr;
  };
  // The pieces of a split pass: a neighbour view over them and their number.
  struct PieceView {
    DeviceNeighbours nb;
    uint32_t count;
  };
  PieceView pieces(Pieces part) const;
  void partitionPieces();
  // Pieces::kInterior between sortOwned and the merge: the block list of the owned particles
  // and its pieces split as partitionPieces does, built on the first pass that asks (the merge
  // rebuilds both).
  void ownedInteriorPieces();
  // Steps 3 of buildNeighbours: the block list and pieces of the n sorted keys (two counts read).
  void buildBlocks(uint32_t n);

  // A device array that only grows; preserve keeps its first `keep` elements.
  template <class T>
  void growDevice(T*& p, std::size_t& cap, std::size_t need, bool preserve, std::size_t keep) {
    if (need <= cap && p) return;
    const std::size_t c = std::max({need, cap * 3 / 2, std::size_t(64)});
    T* q = alloc<T>(c);
    if (preserve && keep > 0)
      CUDA_CHECK(cudaMemcpyAsync(q, p, keep * sizeof(T), cudaMemcpyDeviceToDevice, m_stream));
    syncStream();
    release(p, cap * sizeof(T));
    p = q;
    cap = c;
  }

  // Per-particle distribution buffers at the particle capacity (first use, and after growth).
  void ensureDist();

  // Particle arrays for `need` particles, keeping particles [0, m_n) and their keys and flags.
  void reserveParticles(std::size_t need);

  // Stable compaction of in[k] (or k) where flags[k]; returns the count (one 4-byte read).
  std::size_t selectCount(const uint32_t* in, const uint8_t* flags, uint32_t n, uint32_t* out);

  const ParticleRecord* packRecords(const uint32_t* idx, std::size_t n,
                                    const uint64_t* split, int num_ranks,
                                    const char* part);
  const ParticleRecord* downloadRecords(std::size_t n, const char* part);
  // Records appended at m_n (kind | kind_or), live, with their keys.
  void appendRecords(const ParticleRecord* r, std::size_t n, uint32_t kind_or, const char* part);

  uint32_t* refreshBase(HaloField f);

  // Probe samples (cuda_probes.cpp): the query's arrays (uploaded when the query changes), the
  // kernel's output words and its point-probe rows (grown when a sample has more terms).
  struct ProbeBuffers {
    ProbeQuery query;  // as last uploaded
    bool uploaded = false;
    ProbeGroup* groups = nullptr;
    ProbePoint* points = nullptr;
    ProbeGauge* gauges = nullptr;
    unsigned long long* words = nullptr;
    ProbeRow* rows = nullptr;
    std::size_t groups_cap = 0, points_cap = 0, gauges_cap = 0, words_cap = 0, rows_cap = 0;
  };
  void uploadProbeQuery(const ProbeQuery& q);

  int threads() const { return m_opt.max_block_particles; }
  // Density, wall pressure and forces give each particle tpp threads: a piece holds about
  // (R / spacing)^3 particles (~14 at h = 1.2 dx), so one thread per particle leaves most lanes
  // idle. tpp = 1 gives the CPU backend's exact summation order.
  int tpp() const {
    int t = 1;
    while (t * 2 <= m_opt.threads_per_particle && t < 32 && m_opt.max_block_particles * t * 2 <= 1024)
      t *= 2;
    return t;
  }
  int pairThreads() const { return m_opt.max_block_particles * tpp(); }

  // ---- host <-> device scalars --------------------------------------------------------------
  // m_dist.ints[first .. first + count) after the work queued so far, in one synchronisation.
  const int* readInts(int first, int count) {
    CUDA_CHECK(cudaMemcpyAsync(m_dist.h_ints + first, m_dist.ints + first,
                               std::size_t(count) * sizeof(int), cudaMemcpyDeviceToHost,
                               m_stream));
    waitStream();
    return m_dist.h_ints + first;
  }
  // The host waits for the work queued so far (counted: hostSyncs).
  void syncStream() {
    ++m_syncs;
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
  }
  // The same where counts are read back: while messages are in flight (setPassProgress)
  // it polls the stream and lets them progress in between (Open MPI has no progress thread).
  void waitStream() {
    if (!m_progress) {
      syncStream();
      return;
    }
    ++m_syncs;
    for (;;) {
      const cudaError_t e = cudaStreamQuery(m_stream);
      if (e == cudaSuccess) return;
      if (e != cudaErrorNotReady) CUDA_CHECK(e);
      m_progress();
    }
  }
  // CUB select of flagged entries with the count left on the device (*d_num).
  void selectInto(const uint32_t* in, const uint8_t* flags, uint32_t n, uint32_t* out,
                  int* d_num) {
    ensureTemp(selectTempBytes(n));
    launchSelectFlagged(m_temp, m_temp_bytes, in, flags, n, out, d_num, m_stream);
    debugSync();
  }
  // Through pinned memory: a copy into pageable memory would return only once the stream has
  // drained, with no chance to poll.
  int readScalar(const int* d) {
    CUDA_CHECK(cudaMemcpyAsync(m_h_scalar, d, sizeof(int), cudaMemcpyDeviceToHost, m_stream));
    waitStream();
    return *m_h_scalar;
  }
  DeviceScalars readScalars() {
    DeviceScalars sc;
    CUDA_CHECK(cudaMemcpyAsync(&sc, m_scalars, sizeof sc, cudaMemcpyDeviceToHost, m_stream));
    syncStream();
    return sc;
  }
  std::vector<uint32_t> fetch(const uint32_t* d, std::size_t count) {
    std::vector<uint32_t> h(count);
    if (count == 0) return h;
    CUDA_CHECK(cudaMemcpyAsync(h.data(), d, count * sizeof(uint32_t), cudaMemcpyDeviceToHost,
                               m_stream));
    syncStream();
    return h;
  }

  void debugSync() {
    if (m_opt.gpu_debug) {
      CUDA_CHECK(cudaStreamSynchronize(m_stream));  // not counted: debugging
      CUDA_CHECK(cudaDeviceSynchronize());
      CUDA_CHECK(cudaGetLastError());
    }
  }

  // Same guard logic as the CPU backend, on the one offending particle copied back.
  void describe(uint32_t i, StepStatus& st);

  // ---- stage timing with CUDA events (resolved lazily: no extra synchronisation) ------------
  using EventPair = std::pair<cudaEvent_t, cudaEvent_t>;
  struct Pending {
    std::string stage;
    EventPair events;
  };

  void beginStage(const char* stage);
  void endStage();
  void resolveTimes() const;

  BackendOptions m_opt;
  MortonTables m_tables;
  PhysicsParams m_phys{};
  SurfaceParams m_surf{};
  int m_end_bit = kKeyBits;
  cudaStream_t m_stream = nullptr;
  std::function<void()> m_progress;  // setPassProgress
  int* m_h_scalar = nullptr;         // pinned, readScalar
  std::uint64_t m_syncs = 0;         // hostSyncs

  std::size_t m_n = 0, m_cap = 0, m_n_fluid = 0;
  int m_cur = 0, m_key_sel = 0, m_val_sel = 0;
  float4* m_pos[2] = {nullptr, nullptr};
  float4* m_vel[2] = {nullptr, nullptr};
  float2* m_rhop[2] = {nullptr, nullptr};
  // Pinned host staging: 0-2 pos, vel, rho/p (upload/download), 3 records out, 4 records in,
  // 5 refresh words out, 6 block lists, 7 refresh words in, 8-9 probe words and rows.
  static constexpr int kStageSlots = 10;
  void* m_stage[kStageSlots] = {};
  std::size_t m_stage_bytes[kStageSlots] = {};
  DistBuffers m_dist;
  ProbeBuffers m_probe;
  std::map<std::string, std::uint64_t> m_xfer;
  uint32_t* m_id[2] = {nullptr, nullptr};
  uint32_t* m_keys[2] = {nullptr, nullptr};
  uint32_t* m_vals[2] = {nullptr, nullptr};
  DeviceScalars* m_scalars = nullptr;
  bool m_predictor = false;      // PCISPH
  std::size_t m_pred_cap = 0;
  float4* m_xstar = nullptr;     // (x*, mass)
  float4* m_anp = nullptr;       // non-pressure accelerations
  float4* m_shift = nullptr;     // shifting: grad C of the last force pass (shiftBuffer)
  std::size_t m_shift_cap = 0;
  bool m_shift_valid = false;    // the last force pass wrote m_shift for this state
  void* m_temp = nullptr;
  std::size_t m_temp_bytes = 0;

  bool m_blocks_valid = false;
  int m_num_blocks = 0, m_num_pieces = 0;

  std::vector<void*> m_allocs;
  std::size_t m_alloc_bytes = 0;

  mutable std::vector<EventPair> m_event_pool;
  mutable std::vector<Pending> m_pending;
  Pending m_open;
  mutable std::map<std::string, double> m_times;
};

}  // namespace sph
