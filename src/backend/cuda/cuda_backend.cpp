// CUDA backend, core stages: upload/download, the (key, id) sort and block list, the density
// and force passes, PCISPH, the surface, stage timing (cuda_backend.h describes the layout).
#include "backend/cuda/cuda_backend.h"

namespace sph {

void CudaBackend::upload(const ParticleStore& s) {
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
  m_dist.n_mig = m_dist.n_cand = m_dist.n_removed = 0;
  m_dist.n_exp_fluid = m_dist.n_exp_wall = m_dist.n_imp_fluid = m_dist.n_imp_wall = 0;
  m_dist.pieces_split = false;
  m_dist.owned_sorted = false;
  m_dist.n_exp_pieces = 0;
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
  syncStream();
}

void CudaBackend::download(ParticleStore& s) {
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
  syncStream();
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

void CudaBackend::sortAndBlocks(bool compact) {
  uint32_t n = uint32_t(m_n);
  const uint32_t n_all = n;
  beginStage("keys+sort");
  if (compact && m_dist.owned_sorted) {
    mergeGhosts();
    n = uint32_t(m_n);
  } else {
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
      sortByKeyAndId(n, m_id[m_cur]);
      gatherParticles(m_vals[m_val_sel], n);
    }
    m_n = n;
  }
  m_dist.owned_sorted = false;
  m_dist.owned_blocks = false;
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
  buildBlocks(n);
  if (compact && m_dist.num_ranks > 1) {
    partitionPieces();
  } else {  // one rank (also an open scene's staged sort): no piece holds an export
    m_dist.pieces_split = false;
    m_dist.n_exp_pieces = m_dist.n_border_pieces = m_dist.n_interior_pieces = 0;
  }
}

void CudaBackend::buildBlocks(uint32_t n) {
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

void CudaBackend::sortOwned() {
  // The compacting sort's first half, queued while the host exchanges the ghost records: the
  // owned particles (live; their count is known, so nothing is read back) are sorted and
  // gathered, the export lists follow them, and their sorted keys are kept in m_dist.keys for
  // the merge (mergeGhosts), which reallocation (reserveParticles) preserves.
  if (m_dist.num_ranks <= 1 || m_dist.owned_sorted) return;
  beginStage("keys+sort");
  const uint32_t n_all = uint32_t(m_n), o = uint32_t(m_dist.n_owned);
  if (n_all > 0) {
    ensureTemp(selectTempBytes(n_all));
    launchSelectFlagged(m_temp, m_temp_bytes, nullptr, m_dist.live, n_all, m_vals[m_val_sel],
                        &m_scalars->num_selected, m_stream);
    debugSync();
    if (m_opt.gpu_debug && readScalar(&m_scalars->num_selected) != int(o))
      throw std::logic_error("cuda backend: sortOwned found " +
                             std::to_string(readScalar(&m_scalars->num_selected)) +
                             " live particles, " + std::to_string(o) + " owned");
  }
  if (o > 0) {
    launchGatherKeys(m_dist.keys, m_vals[m_val_sel], o, m_keys[m_key_sel], m_stream);
    sortByKeyAndId(o, m_id[m_cur]);
    gatherParticles(m_vals[m_val_sel], o);
    launchInvert(m_vals[m_val_sel], o, m_dist.inv, m_stream);
    launchRemap(m_dist.exp_fluid, uint32_t(m_dist.n_exp_fluid), m_dist.inv, m_stream);
    launchRemap(m_dist.exp_wall, uint32_t(m_dist.n_exp_wall), m_dist.inv, m_stream);
    CUDA_CHECK(cudaMemcpyAsync(m_dist.keys, m_keys[m_key_sel], std::size_t(o) * sizeof(uint32_t),
                               cudaMemcpyDeviceToDevice, m_stream));
    debugSync();
  }
  m_n = o;
  m_dist.owned_sorted = true;
  m_dist.owned_blocks = false;
  endStage();
}

void CudaBackend::mergeGhosts() {
  // Owned [0, o) in (key, id) order (sortOwned), the ghosts [o, n) as received; both with their
  // keys in m_dist.keys. The ghosts are sorted alone, then every particle's place in the order
  // of both is computed (launchMergeOrder) and the arrays gathered once more: the same order,
  // bit for bit, as one sort of everything.
  const uint32_t o = uint32_t(m_dist.n_owned), n = uint32_t(m_n), g = n - o;
  if (g > 0 && m_dist.ghost_base != o)
    throw std::logic_error("cuda backend: ghosts appended at " + std::to_string(m_dist.ghost_base) +
                           " after " + std::to_string(o) + " sorted owned particles");
  if (g > 0) {
    launchComputeKeys(m_pos[m_cur] + o, m_keys[m_key_sel], m_vals[m_val_sel], g, m_phys.grid,
                      m_stream);
    sortByKeyAndId(g, m_id[m_cur] + o);
  }
  uint32_t* perm = m_vals[1 - m_val_sel];
  uint32_t* keys = m_keys[1 - m_key_sel];
  launchMergeOrder(m_dist.keys, m_id[m_cur], o, m_keys[m_key_sel], m_vals[m_val_sel],
                   m_id[m_cur] + o, g, perm, keys, m_stream);
  m_key_sel = 1 - m_key_sel;
  m_val_sel = 1 - m_val_sel;
  if (n > 0) gatherParticles(perm, n);
}

void CudaBackend::sortByKeyAndId(uint32_t n, const uint32_t* ids) {
  ensureTemp(sortTempBytes(n, m_end_bit));
  launchSortPairs(m_temp, m_temp_bytes, m_keys, &m_key_sel, m_vals, &m_val_sel, n, m_end_bit,
                  m_stream);
  debugSync();
  // Equal keys (one grid cell) in id order: the order depends on (key, id) only.
  launchSortRunsById(m_keys[m_key_sel], m_vals[m_val_sel], ids, n, m_stream);
  debugSync();
}

void CudaBackend::gatherParticles(const uint32_t* perm, uint32_t n) {
  launchGather(particles(m_cur), particles(1 - m_cur), perm, n, m_stream);
  debugSync();
  m_cur = 1 - m_cur;
}

StepStatus CudaBackend::computeForces() {
  beginStage("forces+integrate");
  CUDA_CHECK(cudaMemsetAsync(&m_scalars->vmax2, 0, 2 * sizeof(uint32_t), m_stream));
  launchForces(particles(m_cur), acceleration(), neighbours(), uint32_t(m_num_pieces),
               pairThreads(), m_phys, m_scalars, m_stream, tpp(), shiftBuffer());
  debugSync();
  const DeviceScalars sc = readScalars();
  endStage();
  StepStatus st;
  st.max_speed = std::sqrt(bitsToFloat(sc.vmax2));
  st.max_accel = std::sqrt(bitsToFloat(sc.amax2));
  return st;
}

StepStatus CudaBackend::computeNonPressureForces() {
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

void CudaBackend::predict(float dt) {
  requirePredictor("predict");
  beginStage("pcisph predict");
  launchPredict(particles(m_cur), acceleration(), m_xstar, uint32_t(m_n), dt, m_phys, m_stream);
  debugSync();
  endStage();
}

float CudaBackend::predictedDensity(const PcisphParams& q) {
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

StepStatus CudaBackend::pressureForces() {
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

StepStatus CudaBackend::integrate(float dt) {
  beginStage("forces+integrate");
  CUDA_CHECK(cudaMemsetAsync(&m_scalars->status, 0, sizeof(uint32_t), m_stream));
  CUDA_CHECK(cudaMemsetAsync(&m_scalars->first_bad, 0xFF, sizeof(uint32_t), m_stream));
  // The shift of the last WCSPH force pass (PCISPH never shifts: config_checks).
  launchIntegrate(particles(m_cur), acceleration(), uint32_t(m_n), dt, m_phys, m_scalars,
                  m_stream, m_shift_valid ? m_shift : nullptr);
  debugSync();
  const DeviceScalars sc = readScalars();
  endStage();
  resolveTimes();
  StepStatus st;
  if (sc.status != 0 && sc.first_bad < m_n) describe(sc.first_bad, st);
  return st;
}

std::vector<uint32_t> CudaBackend::surfaceParticles() {
  beginStage("surface");
  std::vector<uint32_t> out;
  if (m_num_pieces > 0) {
    const uint32_t* idx = nullptr;
    const int count = extractSurface(idx);
    out.resize(std::size_t(count));
    if (count > 0) {
      CUDA_CHECK(cudaMemcpyAsync(out.data(), idx, out.size() * sizeof(uint32_t),
                                 cudaMemcpyDeviceToHost, m_stream));
      syncStream();
    }
  }
  endStage();
  resolveTimes();
  return out;
}

bool CudaBackend::deviceSurface(DeviceSurface& v) {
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

BlockList CudaBackend::blockList() {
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

NeighbourStats CudaBackend::neighbourStats() {
  NeighbourStats st;
  if (!m_blocks_valid || m_num_pieces == 0 || m_n_fluid == 0) return st;
  CUDA_CHECK(cudaMemsetAsync(&m_scalars->neighbours, 0, 3 * sizeof(unsigned long long),
                             m_stream));
  launchNeighbourStats(particles(m_cur), neighbours(), uint32_t(m_num_pieces), threads(), m_phys,
                       m_scalars, m_stream);
  debugSync();
  const DeviceScalars sc = readScalars();
  st.mean_neighbours = double(sc.neighbours) / double(m_n_fluid);
  st.mean_candidates = double(sc.candidates) / double(m_n_fluid);
  st.mean_staged = double(sc.staged) / double(m_n_fluid);
  return st;
}

void CudaBackend::releaseParticleBuffers(std::size_t old) {
  for (int b = 0; b < 2; ++b) {
    release(m_pos[b], old * sizeof(float4));
    release(m_vel[b], old * sizeof(float4));
    release(m_rhop[b], old * sizeof(float2));
    release(m_id[b], old * sizeof(uint32_t));
    release(m_keys[b], (old + 1) * sizeof(uint32_t));
    release(m_vals[b], (old + 1) * sizeof(uint32_t));
  }
}

void CudaBackend::ensureCapacity(std::size_t n) {
  if (n <= m_cap && m_pos[0]) return;
  syncStream();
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

void CudaBackend::ensurePredictor() {
  const std::size_t want = m_predictor ? std::max<std::size_t>(m_cap, 1) : 0;
  if (want == m_pred_cap) return;
  syncStream();
  release(m_xstar, m_pred_cap * sizeof(float4));
  release(m_anp, m_pred_cap * sizeof(float4));
  m_xstar = m_anp = nullptr;
  m_pred_cap = want;
  if (want == 0) return;
  m_xstar = alloc<float4>(want);
  m_anp = alloc<float4>(want);
  CUDA_CHECK(cudaMemsetAsync(m_anp, 0, want * sizeof(float4), m_stream));
}

float4* CudaBackend::shiftBuffer() {
  m_shift_valid = false;
  if (m_phys.shifting != Shifting::kFickian) return nullptr;
  if (m_shift_cap < m_n || !m_shift) {
    syncStream();
    release(m_shift, m_shift_cap * sizeof(float4));
    m_shift_cap = std::max<std::size_t>(m_cap, 1);
    m_shift = alloc<float4>(m_shift_cap);
  }
  m_shift_valid = true;
  return m_shift;
}

void CudaBackend::ensureTemp(std::size_t bytes) {
  if (bytes <= m_temp_bytes && m_temp) return;
  syncStream();
  release(m_temp, m_temp_bytes);
  m_temp = nullptr;
  // Geometric too (a growing particle count asks for a little more every few steps).
  m_temp_bytes = std::max<std::size_t>({bytes, 256, m_temp_bytes * 3 / 2});
  m_temp = alloc<unsigned char>(m_temp_bytes);
}

int CudaBackend::extractSurface(const uint32_t*& out_idx) {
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

void CudaBackend::describe(uint32_t i, StepStatus& st) {
  float4 x, v;
  float2 q;
  uint32_t id = 0;
  CUDA_CHECK(cudaMemcpyAsync(&x, m_pos[m_cur] + i, sizeof x, cudaMemcpyDeviceToHost, m_stream));
  CUDA_CHECK(cudaMemcpyAsync(&v, m_vel[m_cur] + i, sizeof v, cudaMemcpyDeviceToHost, m_stream));
  CUDA_CHECK(cudaMemcpyAsync(&q, m_rhop[m_cur] + i, sizeof q, cudaMemcpyDeviceToHost, m_stream));
  CUDA_CHECK(cudaMemcpyAsync(&id, m_id[m_cur] + i, sizeof id, cudaMemcpyDeviceToHost, m_stream));
  syncStream();
  const uint32_t f = guardFlags(m_phys, Vec3{x.x, x.y, x.z}, Vec3{v.x, v.y, v.z}, q.x);
  st.flags = f;
  st.particle_index = i;
  st.particle_id = id;
  if (f & kStatusNaN) st.value = std::numeric_limits<float>::quiet_NaN();
  else if (f & kStatusEscaped) st.value = 0.0f;
  else st.value = q.x;
}

void CudaBackend::beginStage(const char* stage) {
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

void CudaBackend::endStage() {
  if (!m_opt.stage_timing) return;
  CUDA_CHECK(cudaEventRecord(m_open.events.second, m_stream));
  m_pending.push_back(m_open);
  if (m_pending.size() > 256) resolveTimes();
}

void CudaBackend::resolveTimes() const {
  for (const auto& p : m_pending) {
    CUDA_CHECK(cudaEventSynchronize(p.events.second));
    float ms = 0.0f;
    CUDA_CHECK(cudaEventElapsedTime(&ms, p.events.first, p.events.second));
    m_times[p.stage] += double(ms);
    m_event_pool.push_back(p.events);
  }
  m_pending.clear();
}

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