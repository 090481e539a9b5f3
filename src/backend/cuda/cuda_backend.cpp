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
// so after buildNeighbours nothing else is allocated per step. Density runs as the CPU's two
// passes: fluid density + Tait pressure, then the wall pressure of boundary particles.
// Ghost particles (MPI halo) are neighbours only. The distribution stages (backend.h) run on the
// device over buffers allocated only when used (m_dist: keys, flags, candidate, export and import
// lists, records); only packed records, refresh words, block lists and counts cross PCIe, through
// the pinned staging buffers, and every such copy is counted by part (transferBytes()).
// PCISPH (setPredictorEnabled) adds two float4 arrays, 32 B per particle: the predicted
// positions (x*, mass) and the non-pressure accelerations of the step.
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
#include "forces.cuh"
#include "distribution.cuh"
#include "halo_select.cuh"
#include "pcisph_launch.cuh"
#include "sort_keys.cuh"
#include "surface.cuh"

namespace sph {

namespace {

float bitsToFloat(uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}
uint32_t floatToBits(float f) {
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

  void upload(const ParticleStore& s) override {
    const std::size_t n = s.size();
    if (n >= (std::size_t(1) << 31))
      throw std::runtime_error("CUDA backend: " + std::to_string(n) +
                               " particles; at most 2^31 - 1 per device (32-bit sorted indices)");
    ensureCapacity(n);
    ensurePredictor();
    m_n = n;
    m_cur = 0;
    m_key_sel = m_val_sel = 0;
    m_blocks_valid = false;
    m_num_blocks = m_num_pieces = 0;
    m_n_fluid = 0;
    m_dist.n_owned = n;
    m_dist.n_mig = m_dist.n_cand = 0;
    m_dist.n_exp_fluid = m_dist.n_exp_wall = m_dist.n_imp_fluid = m_dist.n_imp_wall = 0;
    if (n == 0) return;
    float4* pos = staging<float4>(0, n);
    float4* vel = staging<float4>(1, n);
    float2* rhop = staging<float2>(2, n);
    for (std::size_t i = 0; i < n; ++i) {
      pos[i] = make_float4(s.x[i], s.y[i], s.z[i], s.mass[i]);
      vel[i] = make_float4(s.vx[i], s.vy[i], s.vz[i], bitsToFloat(s.kind[i]));
      rhop[i] = make_float2(s.rho[i], s.p[i]);
      m_n_fluid += (s.kind[i] == kFluid);
    }
    CUDA_CHECK(cudaMemcpyAsync(m_pos[0], pos, n * sizeof(float4), cudaMemcpyHostToDevice,
                               m_stream));
    CUDA_CHECK(cudaMemcpyAsync(m_vel[0], vel, n * sizeof(float4), cudaMemcpyHostToDevice,
                               m_stream));
    CUDA_CHECK(cudaMemcpyAsync(m_rhop[0], rhop, n * sizeof(float2), cudaMemcpyHostToDevice,
                               m_stream));
    CUDA_CHECK(cudaMemcpyAsync(m_id[0], s.id.data(), n * sizeof(uint32_t), cudaMemcpyHostToDevice,
                               m_stream));
    m_xfer["state"] += n * (2 * sizeof(float4) + sizeof(float2) + sizeof(uint32_t));
    // Accelerations start at zero (as in the CPU backend) until the first force pass.
    CUDA_CHECK(cudaMemsetAsync(m_vel[1], 0, n * sizeof(float4), m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
  }

  void download(ParticleStore& s) override {
    const std::size_t n = m_n;
    s.resize(n);
    if (n == 0) return;
    float4* pos = staging<float4>(0, n);
    float4* vel = staging<float4>(1, n);
    float2* rhop = staging<float2>(2, n);
    CUDA_CHECK(cudaMemcpyAsync(pos, m_pos[m_cur], n * sizeof(float4), cudaMemcpyDeviceToHost,
                               m_stream));
    CUDA_CHECK(cudaMemcpyAsync(vel, m_vel[m_cur], n * sizeof(float4), cudaMemcpyDeviceToHost,
                               m_stream));
    CUDA_CHECK(cudaMemcpyAsync(rhop, m_rhop[m_cur], n * sizeof(float2), cudaMemcpyDeviceToHost,
                               m_stream));
    CUDA_CHECK(cudaMemcpyAsync(s.id.data(), m_id[m_cur], n * sizeof(uint32_t),
                               cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    m_xfer["state"] += n * (2 * sizeof(float4) + sizeof(float2) + sizeof(uint32_t));
    for (std::size_t i = 0; i < n; ++i) {
      s.x[i] = pos[i].x;
      s.y[i] = pos[i].y;
      s.z[i] = pos[i].z;
      s.mass[i] = pos[i].w;
      s.vx[i] = vel[i].x;
      s.vy[i] = vel[i].y;
      s.vz[i] = vel[i].z;
      s.kind[i] = floatToBits(vel[i].w);
      s.rho[i] = rhop[i].x;
      s.p[i] = rhop[i].y;
    }
  }

  std::size_t size() const override { return m_n; }

  void buildNeighbours() override { sortAndBlocks(false); }

  // Keys, the (key, id) sort and the gather, then the block list. With compact, only the live
  // particles (distribution stages: owned + received, keys already in m_dist.keys) are sorted,
  // and the export and ghost lists are moved to the sorted indices.
  void sortAndBlocks(bool compact) {
    uint32_t n = uint32_t(m_n);
    const uint32_t n_all = n;
    beginStage("keys+sort");
    if (compact && n_all > 0) {
      n = uint32_t(selectCount(nullptr, m_dist.live, n_all, m_vals[m_val_sel]));
      launchGatherKeys(m_dist.keys, m_vals[m_val_sel], n, m_keys[m_key_sel], m_stream);
      debugSync();
    } else if (n > 0) {
      launchComputeKeys(m_pos[m_cur], m_keys[m_key_sel], m_vals[m_val_sel], n, m_phys.grid,
                        m_stream);
      debugSync();
    }
    if (n > 0) {
      ensureTemp(sortTempBytes(n, m_end_bit));
      launchSortPairs(m_temp, m_temp_bytes, m_keys, &m_key_sel, m_vals, &m_val_sel, n, m_end_bit,
                      m_stream);
      debugSync();
      // Equal keys (one grid cell) in id order: the order depends on (key, id) only.
      launchSortRunsById(m_keys[m_key_sel], m_vals[m_val_sel], m_id[m_cur], n, m_stream);
      debugSync();
      launchGather(particles(m_cur), particles(1 - m_cur), m_vals[m_val_sel], n, m_stream);
      debugSync();
      m_cur = 1 - m_cur;
    }
    m_n = n;
    if (compact && n > 0) {
      // Export and ghost lists to the sorted indices: inv[old index] = new index.
      launchInvert(m_vals[m_val_sel], n, m_dist.inv, m_stream);
      launchRemap(m_dist.exp_fluid, uint32_t(m_dist.n_exp_fluid), m_dist.inv, m_stream);
      launchRemap(m_dist.exp_wall, uint32_t(m_dist.n_exp_wall), m_dist.inv, m_stream);
      launchRemapRange(uint32_t(m_dist.ghost_base),
                       uint32_t(m_dist.n_imp_fluid + m_dist.n_imp_wall), m_dist.inv, m_dist.imp,
                       m_stream);
      debugSync();
    }
    endStage();

    beginStage("blocks");
    m_blocks_valid = true;
    m_num_blocks = m_num_pieces = 0;
    if (n > 0) {
      ensureTemp(blocksTempBytes(n));
      uint32_t* counts = m_vals[1];
      launchBlockRuns(m_temp, m_temp_bytes, m_keys[m_key_sel], n, m_phys.grid.block_shift,
                      blockKeys(), counts, &m_scalars->num_blocks, m_stream);
      debugSync();
      m_num_blocks = readScalar(&m_scalars->num_blocks);
      uint32_t* piece_base = reinterpret_cast<uint32_t*>(m_pos[1 - m_cur]);
      launchPieces(m_temp, m_temp_bytes, counts, m_num_blocks, n, m_opt.max_block_particles,
                   blockStart(), piece_base + 3 * m_cap, pieceStart(), pieceCount(), pieceBlock(),
                   &m_scalars->num_pieces, m_stream);
      debugSync();
      m_num_pieces = readScalar(&m_scalars->num_pieces);
    }
    endStage();
  }

  void computeDensity() override {
    computeFluidDensity();
    computeWallPressure();
  }
  void computeFluidDensity() override {
    beginStage("density");
    launchFluidDensity(particles(m_cur), neighbours(), uint32_t(m_num_pieces), pairThreads(),
                       m_phys, m_stream, tpp());
    debugSync();
    endStage();
  }
  void computeWallPressure() override {
    beginStage("density");
    launchWallPressure(particles(m_cur), neighbours(), uint32_t(m_num_pieces), pairThreads(),
                       m_phys, m_stream, tpp());
    debugSync();
    endStage();
  }

  StepStatus computeForces() override {
    beginStage("forces+integrate");
    CUDA_CHECK(cudaMemsetAsync(&m_scalars->vmax2, 0, 2 * sizeof(uint32_t), m_stream));
    launchForces(particles(m_cur), acceleration(), neighbours(), uint32_t(m_num_pieces),
                 pairThreads(), m_phys, m_scalars, m_stream, tpp());
    debugSync();
    const DeviceScalars sc = readScalars();
    endStage();
    StepStatus st;
    st.max_speed = std::sqrt(bitsToFloat(sc.vmax2));
    st.max_accel = std::sqrt(bitsToFloat(sc.amax2));
    return st;
  }

  // ---- PCISPH stages (pcisph_launch.cuh) ---------------------------------------------------
  void setPredictorEnabled(bool on) override {
    m_predictor = on;
    ensurePredictor();
  }
  StepStatus computeNonPressureForces() override {
    requirePredictor("computeNonPressureForces");
    beginStage("forces+integrate");
    CUDA_CHECK(cudaMemsetAsync(&m_scalars->vmax2, 0, 2 * sizeof(uint32_t), m_stream));
    launchNonPressureForces(particles(m_cur), acceleration(), m_anp, neighbours(),
                            uint32_t(m_num_pieces), pairThreads(), m_phys, m_scalars, m_stream,
                            tpp());
    debugSync();
    const DeviceScalars sc = readScalars();
    endStage();
    return motionStatus(sc);
  }
  void predict(float dt) override {
    requirePredictor("predict");
    beginStage("pcisph predict");
    launchPredict(particles(m_cur), acceleration(), m_xstar, uint32_t(m_n), dt, m_phys, m_stream);
    debugSync();
    endStage();
  }
  float predictedDensity(const PcisphParams& q) override {
    requirePredictor("predictedDensity");
    beginStage("pcisph density");
    CUDA_CHECK(cudaMemsetAsync(&m_scalars->rho_err, 0, sizeof(uint32_t), m_stream));
    launchPredictedDensity(particles(m_cur), m_xstar, neighbours(), uint32_t(m_num_pieces),
                           pairThreads(), m_phys, q, m_scalars, m_stream, tpp());
    debugSync();
    const DeviceScalars sc = readScalars();  // the loop's one synchronisation per iteration
    endStage();
    return bitsToFloat(sc.rho_err);
  }
  StepStatus pressureForces() override {
    requirePredictor("pressureForces");
    beginStage("pcisph forces");
    CUDA_CHECK(cudaMemsetAsync(&m_scalars->vmax2, 0, 2 * sizeof(uint32_t), m_stream));
    launchPressureForces(particles(m_cur), acceleration(), m_anp, neighbours(),
                         uint32_t(m_num_pieces), pairThreads(), m_phys, m_scalars, m_stream,
                         tpp());
    debugSync();
    const DeviceScalars sc = readScalars();
    endStage();
    return motionStatus(sc);
  }

  StepStatus integrate(float dt) override {
    beginStage("forces+integrate");
    CUDA_CHECK(cudaMemsetAsync(&m_scalars->status, 0, sizeof(uint32_t), m_stream));
    CUDA_CHECK(cudaMemsetAsync(&m_scalars->first_bad, 0xFF, sizeof(uint32_t), m_stream));
    launchIntegrate(particles(m_cur), acceleration(), uint32_t(m_n), dt, m_phys, m_scalars,
                    m_stream);
    debugSync();
    const DeviceScalars sc = readScalars();
    endStage();
    resolveTimes();
    StepStatus st;
    if (sc.status != 0 && sc.first_bad < m_n) describe(sc.first_bad, st);
    return st;
  }

  std::vector<uint32_t> surfaceParticles() override {
    beginStage("surface");
    std::vector<uint32_t> out;
    if (m_num_pieces > 0) {
      const uint32_t* idx = nullptr;
      const int count = extractSurface(idx);
      out.resize(std::size_t(count));
      if (count > 0) {
        CUDA_CHECK(cudaMemcpyAsync(out.data(), idx, out.size() * sizeof(uint32_t),
                                   cudaMemcpyDeviceToHost, m_stream));
        CUDA_CHECK(cudaStreamSynchronize(m_stream));
      }
    }
    endStage();
    resolveTimes();
    return out;
  }

  bool deviceSurface(DeviceSurface& v) override {
    beginStage("surface");
    v = DeviceSurface{};
    const uint32_t* idx = nullptr;
    const int count = m_num_pieces > 0 ? extractSurface(idx) : 0;
    endStage();
    resolveTimes();
    v.pos = m_pos[m_cur];
    v.vel = m_vel[m_cur];
    v.indices = idx;
    v.count = std::size_t(count);
    v.n = m_n;
    v.device = m_opt.device;
    v.stream = m_stream;
    return true;
  }

  BlockList blockList() override {
    BlockList b;
    if (!m_blocks_valid) return b;
    b.keys = fetch(m_keys[m_key_sel], m_n);
    b.block_keys = fetch(blockKeys(), std::size_t(m_num_blocks));
    b.block_start = m_n > 0 ? fetch(blockStart(), std::size_t(m_num_blocks) + 1)
                            : std::vector<uint32_t>{0u};
    b.piece_start = fetch(pieceStart(), std::size_t(m_num_pieces));
    b.piece_count = fetch(pieceCount(), std::size_t(m_num_pieces));
    b.piece_block = fetch(pieceBlock(), std::size_t(m_num_pieces));
    return b;
  }

  NeighbourStats neighbourStats() override {
    NeighbourStats st;
    if (!m_blocks_valid || m_num_pieces == 0 || m_n_fluid == 0) return st;
    CUDA_CHECK(cudaMemsetAsync(&m_scalars->neighbours, 0, 2 * sizeof(unsigned long long),
                               m_stream));
    launchNeighbourStats(particles(m_cur), neighbours(), uint32_t(m_num_pieces), threads(), m_phys,
                         m_scalars, m_stream);
    debugSync();
    const DeviceScalars sc = readScalars();
    st.mean_neighbours = double(sc.neighbours) / double(m_n_fluid);
    st.mean_candidates = double(sc.candidates) / double(m_n_fluid);
    return st;
  }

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
  void releaseParticleBuffers(std::size_t old) {
    for (int b = 0; b < 2; ++b) {
      release(m_pos[b], old * sizeof(float4));
      release(m_vel[b], old * sizeof(float4));
      release(m_rhop[b], old * sizeof(float2));
      release(m_id[b], old * sizeof(uint32_t));
      release(m_keys[b], (old + 1) * sizeof(uint32_t));
      release(m_vals[b], (old + 1) * sizeof(uint32_t));
    }
  }

  // Particle buffers for `n` particles; grows only (no allocation in the step loop).
  void ensureCapacity(std::size_t n) {
    if (n <= m_cap && m_pos[0]) return;
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    const std::size_t old = std::max<std::size_t>(m_cap, 1);
    releaseParticleBuffers(old);
    m_cap = std::max<std::size_t>(n, 1);
    for (int b = 0; b < 2; ++b) {
      m_pos[b] = alloc<float4>(m_cap);
      m_vel[b] = alloc<float4>(m_cap);
      m_rhop[b] = alloc<float2>(m_cap);
      m_id[b] = alloc<uint32_t>(m_cap);
      m_keys[b] = alloc<uint32_t>(m_cap + 1);  // +1: block_start holds the n sentinel
      m_vals[b] = alloc<uint32_t>(m_cap + 1);
    }
    // One CUB temporary buffer, sized for the largest pass at this capacity.
    const uint32_t c = uint32_t(m_cap);
    ensureTemp(std::max({sortTempBytes(c, kKeyBits), blocksTempBytes(c), compactTempBytes(c)}));
  }

  // PCISPH arrays at the particle capacity, allocated only while the predictor is enabled.
  void ensurePredictor() {
    const std::size_t want = m_predictor ? std::max<std::size_t>(m_cap, 1) : 0;
    if (want == m_pred_cap) return;
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    release(m_xstar, m_pred_cap * sizeof(float4));
    release(m_anp, m_pred_cap * sizeof(float4));
    m_xstar = m_anp = nullptr;
    m_pred_cap = want;
    if (want == 0) return;
    m_xstar = alloc<float4>(want);
    m_anp = alloc<float4>(want);
    CUDA_CHECK(cudaMemsetAsync(m_anp, 0, want * sizeof(float4), m_stream));
  }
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

  void ensureTemp(std::size_t bytes) {
    if (bytes <= m_temp_bytes && m_temp) return;
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    release(m_temp, m_temp_bytes);
    m_temp = nullptr;
    m_temp_bytes = std::max<std::size_t>(bytes, 256);
    m_temp = alloc<unsigned char>(m_temp_bytes);
  }

  // ---- views -------------------------------------------------------------------------------
  // Surface flags and compaction into the alternate rhop buffer (valid until the next step);
  // returns the count (one 4-byte read back).
  int extractSurface(const uint32_t*& out_idx) {
    uint32_t* idx = reinterpret_cast<uint32_t*>(m_rhop[1 - m_cur]);
    uint8_t* flags = reinterpret_cast<uint8_t*>(idx + m_cap);
    launchSurfaceFlags(particles(m_cur), neighbours(), uint32_t(m_num_pieces), threads(), m_phys,
                       m_surf, flags, m_stream);
    debugSync();
    ensureTemp(compactTempBytes(uint32_t(m_n)));
    launchCompactFlagged(m_temp, m_temp_bytes, flags, uint32_t(m_n), idx,
                         &m_scalars->num_selected, m_stream);
    debugSync();
    out_idx = idx;
    return readScalar(&m_scalars->num_selected);
  }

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
                            pieceBlock(), m_num_blocks, m_phys.grid.block_shift};
  }
  // ---- distribution stages (backend.h; the order is src/dist/domain.h's) --------------------
 public:
  std::size_t assignOwners(const std::vector<uint64_t>& split, int me) override {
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
    launchAssignOwners(m_vel[m_cur], m_id[m_cur], m_dist.keys, n, m_dist.split, P, me,
                       m_dist.live, m_dist.flag, m_stream);
    debugSync();
    m_dist.n_mig = n > 0 ? selectCount(nullptr, m_dist.flag, n, m_dist.idx) : 0;
    m_dist.n_owned = m_n - ghosts - m_dist.n_mig;
    m_dist.n_imp_fluid = m_dist.n_imp_wall = 0;
    m_dist.n_exp_fluid = m_dist.n_exp_wall = 0;
    m_dist.n_cand = 0;
    endStage();
    return m_dist.n_mig;
  }

  const ParticleRecord* packMigrants() override {
    beginStage("distribution");
    const ParticleRecord* h =
        packRecords(m_dist.idx, m_dist.n_mig, m_dist.split, m_dist.num_ranks, "migrants");
    endStage();
    return h;
  }

  void appendOwned(const ParticleRecord* r, std::size_t n) override {
    beginStage("distribution");
    appendRecords(r, n, 0u, "migrants");
    m_dist.n_owned += n;
    endStage();
  }

  void ownedSortKeys(std::vector<uint64_t>& out, std::vector<uint8_t>& wall) override {
    const std::vector<uint32_t> keys = fetch(m_dist.keys, m_n), ids = fetch(m_id[m_cur], m_n);
    std::vector<uint8_t> live(m_n);
    std::vector<float4> vel(m_n);
    if (m_n > 0) {
      CUDA_CHECK(cudaMemcpyAsync(live.data(), m_dist.live, m_n, cudaMemcpyDeviceToHost, m_stream));
      CUDA_CHECK(cudaMemcpyAsync(vel.data(), m_vel[m_cur], m_n * sizeof(float4),
                                 cudaMemcpyDeviceToHost, m_stream));
      CUDA_CHECK(cudaStreamSynchronize(m_stream));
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
  std::size_t ownedCount() const override { return m_dist.n_owned; }

  std::size_t haloCandidates(int* lo, int* hi) override {
    beginStage("distribution");
    const uint32_t n = uint32_t(m_n);
    const int init[2] = {m_dist.num_ranks, -1};
    CUDA_CHECK(cudaMemcpyAsync(m_dist.ints, init, sizeof init, cudaMemcpyHostToDevice, m_stream));
    launchHaloCandidates(m_dist.keys, m_dist.live, n, m_phys.grid.block_shift, m_dist.split,
                         m_dist.num_ranks, m_dist.me, m_dist.flag, m_dist.ints, m_stream);
    debugSync();
    m_dist.n_cand = n > 0 ? selectCount(nullptr, m_dist.flag, n, m_dist.cand) : 0;
    int span[2];
    CUDA_CHECK(cudaMemcpyAsync(span, m_dist.ints, sizeof span, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    m_xfer["control"] += 2 * sizeof span;
    *lo = m_dist.n_cand > 0 ? span[0] : -1;
    *hi = m_dist.n_cand > 0 ? span[1] : -1;
    endStage();
    return m_dist.n_cand;
  }

  void facingBlocks(int peer, std::vector<uint32_t>& blocks) override {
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
      CUDA_CHECK(cudaStreamSynchronize(m_stream));
      m_xfer["control"] += std::size_t(u) * sizeof(uint32_t);
      blocks.assign(h, h + u);
    }
    endStage();
  }

  void clearExports() override { m_dist.n_exp_fluid = m_dist.n_exp_wall = 0; }

  std::pair<std::size_t, std::size_t> selectExports(
      const std::vector<uint32_t>& peer_blocks) override {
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
    const std::size_t f =
        selectCount(m_dist.cand, m_dist.flag, nc, m_dist.exp_fluid + m_dist.n_exp_fluid);
    const std::size_t w =
        selectCount(m_dist.cand, m_dist.flag2, nc, m_dist.exp_wall + m_dist.n_exp_wall);
    m_dist.n_exp_fluid += f;
    m_dist.n_exp_wall += w;
    endStage();
    return {f, w};
  }

  const ParticleRecord* packExports() override {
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

  void appendGhosts(const ParticleRecord* r, std::size_t n_fluid, std::size_t n_wall) override {
    beginStage("distribution");
    m_dist.ghost_base = m_n;
    appendRecords(r, n_fluid + n_wall, kGhostFlag, "ghosts");
    m_dist.n_imp_fluid = n_fluid;
    m_dist.n_imp_wall = n_wall;
    growDevice(m_dist.imp, m_dist.imp_cap, n_fluid + n_wall, false, 0);
    endStage();
  }

  void sortParticles() override { sortAndBlocks(true); }

  const uint32_t* packRefresh(HaloField f, std::size_t* words) override {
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
      CUDA_CHECK(cudaMemcpyAsync(h, m_dist.words, *words * 4, cudaMemcpyDeviceToHost, m_stream));
      CUDA_CHECK(cudaStreamSynchronize(m_stream));
      m_xfer["refresh"] += *words * 4;
    }
    endStage();
    return h;
  }

  void unpackRefresh(HaloField f, const uint32_t* in, std::size_t words) override {
    const bool wall = f == HaloField::kWallRhoP;
    const std::size_t n = wall ? m_dist.n_imp_wall : m_dist.n_imp_fluid;
    const int w = haloFieldWords(f);
    if (words != n * std::size_t(w))
      throw std::logic_error("cuda backend: refresh of " + std::to_string(words) + " words for " +
                             std::to_string(n) + " ghosts");
    if (n == 0) return;
    beginStage("halo refresh");
    uint32_t* h = staging<uint32_t>(5, words);
    if (h != in) std::memcpy(h, in, words * 4);
    growDevice(m_dist.words, m_dist.words_cap, words, false, 0);
    CUDA_CHECK(cudaMemcpyAsync(m_dist.words, h, words * 4, cudaMemcpyHostToDevice, m_stream));
    m_xfer["refresh"] += words * 4;
    launchScatterWords(refreshBase(f), w, m_dist.imp + (wall ? m_dist.n_imp_fluid : 0),
                       uint32_t(n), m_dist.words, m_stream);
    debugSync();
    CUDA_CHECK(cudaStreamSynchronize(m_stream));  // the staging buffer is reused next
    endStage();
  }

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
    int* ints = nullptr;             // 4 device ints (rank span)
    uint64_t* split = nullptr;
    std::size_t split_cap = 0;
    int num_ranks = 1, me = 0;
    std::size_t n_mig = 0, n_cand = 0, n_owned = 0;
    uint32_t *exp_fluid = nullptr, *exp_wall = nullptr, *imp = nullptr, *blocks = nullptr;
    std::size_t exp_fluid_cap = 0, exp_wall_cap = 0, imp_cap = 0, blocks_cap = 0;
    std::size_t n_exp_fluid = 0, n_exp_wall = 0;
    std::size_t ghost_base = 0, n_imp_fluid = 0, n_imp_wall = 0;
    ParticleRecord* rec = nullptr;
    std::size_t rec_cap = 0;
    uint32_t* words = nullptr;
    std::size_t words_cap = 0;
  };

  // A device array that only grows; preserve keeps its first `keep` elements.
  template <class T>
  void growDevice(T*& p, std::size_t& cap, std::size_t need, bool preserve, std::size_t keep) {
    if (need <= cap && p) return;
    const std::size_t c = std::max({need, cap * 3 / 2, std::size_t(64)});
    T* q = alloc<T>(c);
    if (preserve && keep > 0)
      CUDA_CHECK(cudaMemcpyAsync(q, p, keep * sizeof(T), cudaMemcpyDeviceToDevice, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    release(p, cap * sizeof(T));
    p = q;
    cap = c;
  }

  // Per-particle distribution buffers at the particle capacity (first use, and after growth).
  void ensureDist() {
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
    if (!m_dist.ints) m_dist.ints = alloc<int>(4);
  }

  // Particle arrays for `need` particles, keeping particles [0, m_n) and their keys and flags.
  void reserveParticles(std::size_t need) {
    if (need <= m_cap) return;
    if (need >= (std::size_t(1) << 31))
      throw std::runtime_error("CUDA backend: " + std::to_string(need) +
                               " particles; at most 2^31 - 1 per device (32-bit sorted indices)");
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    const std::size_t c = std::max(need, m_cap * 3 / 2);
    float4 *pos = alloc<float4>(c), *vel = alloc<float4>(c);
    float2* rhop = alloc<float2>(c);
    uint32_t* id = alloc<uint32_t>(c);
    CUDA_CHECK(cudaMemcpyAsync(pos, m_pos[m_cur], m_n * sizeof(float4), cudaMemcpyDeviceToDevice, m_stream));
    CUDA_CHECK(cudaMemcpyAsync(vel, m_vel[m_cur], m_n * sizeof(float4), cudaMemcpyDeviceToDevice, m_stream));
    CUDA_CHECK(cudaMemcpyAsync(rhop, m_rhop[m_cur], m_n * sizeof(float2), cudaMemcpyDeviceToDevice, m_stream));
    CUDA_CHECK(cudaMemcpyAsync(id, m_id[m_cur], m_n * sizeof(uint32_t), cudaMemcpyDeviceToDevice, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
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
                         compactTempBytes(uint32_t(c))}));
    ensurePredictor();
    ensureDist();
  }

  // Stable compaction of in[k] (or k) where flags[k]; returns the count (one 4-byte read).
  std::size_t selectCount(const uint32_t* in, const uint8_t* flags, uint32_t n, uint32_t* out) {
    ensureTemp(selectTempBytes(n));
    launchSelectFlagged(m_temp, m_temp_bytes, in, flags, n, out, &m_scalars->num_selected,
                        m_stream);
    debugSync();
    return std::size_t(readScalar(&m_scalars->num_selected));
  }

  const ParticleRecord* packRecords(const uint32_t* idx, std::size_t n,
                                    const uint64_t* split, int num_ranks,
                                    const char* part) {
    growDevice(m_dist.rec, m_dist.rec_cap, n, false, 0);
    launchPackRecords(particles(m_cur), m_dist.keys, idx, uint32_t(n), split, num_ranks,
                      m_dist.rec, m_stream);
    debugSync();
    return downloadRecords(n, part);
  }
  const ParticleRecord* downloadRecords(std::size_t n, const char* part) {
    ParticleRecord* h = staging<ParticleRecord>(3, n);
    if (n > 0) {
      CUDA_CHECK(cudaMemcpyAsync(h, m_dist.rec, n * sizeof(ParticleRecord),
                                 cudaMemcpyDeviceToHost, m_stream));
      CUDA_CHECK(cudaStreamSynchronize(m_stream));
      m_xfer[part] += n * sizeof(ParticleRecord);
    }
    return h;
  }
  // Records appended at m_n (kind | kind_or), live, with their keys.
  void appendRecords(const ParticleRecord* r, std::size_t n, uint32_t kind_or, const char* part) {
    if (n == 0) return;
    reserveParticles(m_n + n);
    ParticleRecord* h = staging<ParticleRecord>(4, n);
    std::memcpy(h, r, n * sizeof(ParticleRecord));
    growDevice(m_dist.rec, m_dist.rec_cap, n, false, 0);
    CUDA_CHECK(cudaMemcpyAsync(m_dist.rec, h, n * sizeof(ParticleRecord), cudaMemcpyHostToDevice,
                               m_stream));
    m_xfer[part] += n * sizeof(ParticleRecord);
    launchUnpackRecords(m_dist.rec, uint32_t(n), particles(m_cur), uint32_t(m_n), kind_or,
                        m_dist.live, m_stream);
    launchComputeKeys(m_pos[m_cur] + m_n, m_dist.keys + m_n, m_dist.scratch, uint32_t(n),
                      m_phys.grid, m_stream);
    debugSync();
    CUDA_CHECK(cudaStreamSynchronize(m_stream));  // the staging buffer is reused next
    m_n += n;
  }

  uint32_t* refreshBase(HaloField f) {
    if (f == HaloField::kFluidPredicted) {
      requirePredictor("the predicted-position refresh");
      return reinterpret_cast<uint32_t*>(m_xstar);
    }
    return reinterpret_cast<uint32_t*>(m_rhop[m_cur]);
  }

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
  int readScalar(const int* d) {
    int v = 0;
    CUDA_CHECK(cudaMemcpyAsync(&v, d, sizeof v, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    return v;
  }
  DeviceScalars readScalars() {
    DeviceScalars sc;
    CUDA_CHECK(cudaMemcpyAsync(&sc, m_scalars, sizeof sc, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    return sc;
  }
  std::vector<uint32_t> fetch(const uint32_t* d, std::size_t count) {
    std::vector<uint32_t> h(count);
    if (count == 0) return h;
    CUDA_CHECK(cudaMemcpyAsync(h.data(), d, count * sizeof(uint32_t), cudaMemcpyDeviceToHost,
                               m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    return h;
  }

  void debugSync() {
    if (m_opt.gpu_debug) {
      CUDA_CHECK(cudaStreamSynchronize(m_stream));
      CUDA_CHECK(cudaDeviceSynchronize());
      CUDA_CHECK(cudaGetLastError());
    }
  }

  // Same guard logic as the CPU backend, on the one offending particle copied back.
  void describe(uint32_t i, StepStatus& st) {
    float4 x, v;
    float2 q;
    uint32_t id = 0;
    CUDA_CHECK(cudaMemcpyAsync(&x, m_pos[m_cur] + i, sizeof x, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaMemcpyAsync(&v, m_vel[m_cur] + i, sizeof v, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaMemcpyAsync(&q, m_rhop[m_cur] + i, sizeof q, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaMemcpyAsync(&id, m_id[m_cur] + i, sizeof id, cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    const PhysicsParams& P = m_phys;
    uint32_t f = 0;
    for (float val : {x.x, x.y, x.z, v.x, v.y, v.z, q.x})
      if (!std::isfinite(val)) f |= kStatusNaN;
    if (!f) {
      if (x.x < P.domain_min.x || x.y < P.domain_min.y || x.z < P.domain_min.z ||
          x.x > P.domain_max.x || x.y > P.domain_max.y || x.z > P.domain_max.z)
        f |= kStatusEscaped;
      if (q.x > P.density_max || q.x < P.density_min) f |= kStatusDensity;
    }
    st.flags = f;
    st.particle_index = i;
    st.particle_id = id;
    if (f & kStatusNaN) st.value = std::numeric_limits<float>::quiet_NaN();
    else if (f & kStatusEscaped) st.value = 0.0f;
    else st.value = q.x;
  }

  // ---- stage timing with CUDA events (resolved lazily: no extra synchronisation) ------------
  using EventPair = std::pair<cudaEvent_t, cudaEvent_t>;
  struct Pending {
    std::string stage;
    EventPair events;
  };

  void beginStage(const char* stage) {
    if (!m_opt.stage_timing) return;
    if (m_event_pool.empty()) {
      EventPair e;
      CUDA_CHECK(cudaEventCreate(&e.first));
      CUDA_CHECK(cudaEventCreate(&e.second));
      m_event_pool.push_back(e);
    }
    m_open = Pending{stage, m_event_pool.back()};
    m_event_pool.pop_back();
    CUDA_CHECK(cudaEventRecord(m_open.events.first, m_stream));
  }
  void endStage() {
    if (!m_opt.stage_timing) return;
    CUDA_CHECK(cudaEventRecord(m_open.events.second, m_stream));
    m_pending.push_back(m_open);
    if (m_pending.size() > 256) resolveTimes();
  }
  void resolveTimes() const {
    for (const auto& p : m_pending) {
      CUDA_CHECK(cudaEventSynchronize(p.events.second));
      float ms = 0.0f;
      CUDA_CHECK(cudaEventElapsedTime(&ms, p.events.first, p.events.second));
      m_times[p.stage] += double(ms);
      m_event_pool.push_back(p.events);
    }
    m_pending.clear();
  }

  BackendOptions m_opt;
  MortonTables m_tables;
  PhysicsParams m_phys{};
  SurfaceParams m_surf{};
  int m_end_bit = kKeyBits;
  cudaStream_t m_stream = nullptr;

  std::size_t m_n = 0, m_cap = 0, m_n_fluid = 0;
  int m_cur = 0, m_key_sel = 0, m_val_sel = 0;
  float4* m_pos[2] = {nullptr, nullptr};
  float4* m_vel[2] = {nullptr, nullptr};
  float2* m_rhop[2] = {nullptr, nullptr};
  // Pinned host staging: pos, vel, rho/p (upload/download), records out, records in, refresh
  // words, block lists.
  static constexpr int kStageSlots = 8;
  void* m_stage[kStageSlots] = {};
  std::size_t m_stage_bytes[kStageSlots] = {};
  DistBuffers m_dist;
  std::map<std::string, std::uint64_t> m_xfer;
  uint32_t* m_id[2] = {nullptr, nullptr};
  uint32_t* m_keys[2] = {nullptr, nullptr};
  uint32_t* m_vals[2] = {nullptr, nullptr};
  DeviceScalars* m_scalars = nullptr;
  bool m_predictor = false;      // PCISPH
  std::size_t m_pred_cap = 0;
  float4* m_xstar = nullptr;     // (x*, mass)
  float4* m_anp = nullptr;       // non-pressure accelerations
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

}  // namespace

int cudaDeviceCount(std::string* why_not) {
  int count = 0;
  const cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess) {
    (void)cudaGetLastError();  // clear the sticky-free error state
    if (why_not)
      *why_not = std::string("cudaGetDeviceCount failed: ") + cudaGetErrorName(e) + ": " +
                 cudaGetErrorString(e);
    return 0;
  }
  if (count == 0 && why_not) *why_not = "no CUDA device found";
  return count;
}

std::unique_ptr<Backend> makeCudaBackend(const BackendOptions& opt, std::string* why_not) {
  std::string why;
  const int count = cudaDeviceCount(&why);
  if (count == 0) {
    if (why_not) *why_not = why;
    return nullptr;
  }
  if (opt.device < 0 || opt.device >= count) {
    if (why_not)
      *why_not = "CUDA device " + std::to_string(opt.device) + " requested but only " +
                 std::to_string(count) + " present";
    return nullptr;
  }
  try {
    return std::make_unique<CudaBackend>(opt);
  } catch (const std::exception& ex) {
    if (why_not) *why_not = ex.what();
    return nullptr;
  }
}

}  // namespace sph
