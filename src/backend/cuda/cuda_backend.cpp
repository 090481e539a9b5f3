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
// Ghost particles (MPI halo) are neighbours only; readField/writeField move rho and p.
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
#include "halo_fields.cuh"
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

  void buildNeighbours() override {
    const uint32_t n = uint32_t(m_n);
    beginStage("keys+sort");
    if (n > 0) {
      launchComputeKeys(m_pos[m_cur], m_keys[m_key_sel], m_vals[m_val_sel], n, m_phys.grid,
                        m_stream);
      debugSync();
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
      uint32_t* idx = reinterpret_cast<uint32_t*>(m_rhop[1 - m_cur]);
      uint8_t* flags = reinterpret_cast<uint8_t*>(idx + m_cap);
      launchSurfaceFlags(particles(m_cur), neighbours(), uint32_t(m_num_pieces), threads(), m_phys,
                         m_surf, flags, m_stream);
      debugSync();
      ensureTemp(compactTempBytes(uint32_t(m_n)));
      launchCompactFlagged(m_temp, m_temp_bytes, flags, uint32_t(m_n), idx,
                           &m_scalars->num_selected, m_stream);
      debugSync();
      const int count = readScalar(&m_scalars->num_selected);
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

  // Particle buffers for `n` particles; grows only (no allocation in the step loop).
  void ensureCapacity(std::size_t n) {
    if (n <= m_cap && m_pos[0]) return;
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    const std::size_t old = std::max<std::size_t>(m_cap, 1);
    for (int b = 0; b < 2; ++b) {
      release(m_pos[b], old * sizeof(float4));
      release(m_vel[b], old * sizeof(float4));
      release(m_rhop[b], old * sizeof(float2));
      release(m_id[b], old * sizeof(uint32_t));
      release(m_keys[b], (old + 1) * sizeof(uint32_t));
      release(m_vals[b], (old + 1) * sizeof(uint32_t));
    }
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
  // MPI halo refresh: the kernels honour kGhostFlag already (ghosts are neighbours only). The
  // fields go through a host copy of the whole (rho, p) array: simple and correct; the halo is a
  // small part of a rank's particles but the copy is O(n) (see the MPI issue's note).
 public:
  bool supportsGhosts() const override { return true; }
  // Halo refresh: the indices go up and the values come back through pinned staging, and the
  // gather/scatter runs on the device, so only the exported/imported values cross PCIe.
  void readField(ScalarField f, const std::vector<uint32_t>& idx, std::vector<float>& out) override {
    const int c = rhoPComponent(f);
    const std::size_t n = idx.size();
    out.resize(n);
    if (n == 0) return;
    uploadHaloIndices(idx);
    float* h = staging<float>(4, n);
    launchGatherRhoP(m_rhop[m_cur], c, m_halo_idx, uint32_t(n), m_halo_val, m_stream);
    debugSync();
    CUDA_CHECK(cudaMemcpyAsync(h, m_halo_val, n * sizeof(float), cudaMemcpyDeviceToHost, m_stream));
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
    std::memcpy(out.data(), h, n * sizeof(float));
  }
  void writeField(ScalarField f, const std::vector<uint32_t>& idx,
                  const std::vector<float>& in) override {
    const int c = rhoPComponent(f);
    const std::size_t n = idx.size();
    if (in.size() != n) throw std::logic_error("cuda backend: writeField sizes differ");
    if (n == 0) return;
    uploadHaloIndices(idx);
    float* h = staging<float>(4, n);
    std::memcpy(h, in.data(), n * sizeof(float));
    CUDA_CHECK(cudaMemcpyAsync(m_halo_val, h, n * sizeof(float), cudaMemcpyHostToDevice, m_stream));
    launchScatterRhoP(m_rhop[m_cur], c, m_halo_idx, uint32_t(n), m_halo_val, m_stream);
    debugSync();
    CUDA_CHECK(cudaStreamSynchronize(m_stream));
  }

 private:
  static int rhoPComponent(ScalarField f) {
    if (f == ScalarField::kDensity) return 0;
    if (f == ScalarField::kPressure) return 1;
    throw std::logic_error("cuda backend: readField/writeField support density and pressure");
  }
  // Copies idx (bounds-checked) to the device index buffer; both halo buffers grow only.
  void uploadHaloIndices(const std::vector<uint32_t>& idx) {
    const std::size_t n = idx.size();
    for (uint32_t i : idx)
      if (i >= m_n) throw std::logic_error("cuda backend: halo index out of range");
    if (n > m_halo_cap) {
      CUDA_CHECK(cudaStreamSynchronize(m_stream));
      release(m_halo_idx, m_halo_cap * sizeof(uint32_t));
      release(m_halo_val, m_halo_cap * sizeof(float));
      m_halo_cap = std::max(n, m_halo_cap * 3 / 2);
      m_halo_idx = alloc<uint32_t>(m_halo_cap);
      m_halo_val = alloc<float>(m_halo_cap);
    }
    uint32_t* h = staging<uint32_t>(3, n);
    std::memcpy(h, idx.data(), n * sizeof(uint32_t));
    CUDA_CHECK(cudaMemcpyAsync(m_halo_idx, h, n * sizeof(uint32_t), cudaMemcpyHostToDevice,
                               m_stream));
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
  // Pinned host staging: pos, vel, rho/p (upload/download), halo indices, halo values.
  void* m_stage[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};
  std::size_t m_stage_bytes[5] = {0, 0, 0, 0, 0};
  uint32_t* m_halo_idx = nullptr;  // device: sorted indices of a halo refresh
  float* m_halo_val = nullptr;     // device: their values
  std::size_t m_halo_cap = 0;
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
