// CPU reference backend (OpenMP). It walks the same block list as the GPU: for every piece of
// at most N particles, the 27 neighbour blocks in the fixed order of neighbourRange, particles
// of each block in sorted order; so its sums run in the same order as the CUDA kernels'.
// Ghost particles (kGhostFlag, MPI halo) enter the sums as neighbours with their base kind and
// are never updated themselves.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include "backend/backend.h"
#include "backend/cpu/cpu_neighbours.h"
#include "density_rate.cuh"
#include "halo_select.cuh"
#include "pair_terms.cuh"
#include "pcisph.cuh"
#include "shifting.cuh"

namespace sph {

namespace {

class CpuBackend final : public Backend {
 public:
  explicit CpuBackend(const BackendOptions& opt) : m_opt(opt) { fillMortonTables(m_tables); }

  std::string name() const override { return "cpu"; }

  void setParams(const PhysicsParams& phys, const SurfaceParams& surf) override {
    m_phys = phys;
    m_surf = surf;
  }
  void upload(const ParticleStore& s) override {
    m_s = s;
    m_n_owned = s.size();
    m_n_removed = 0;
    m_n_imp_fluid = m_n_imp_wall = 0;
    m_exp_fluid.clear();
    m_exp_wall.clear();
    const std::size_t n = s.size();
    m_ax.assign(n, 0.0f);
    m_ay.assign(n, 0.0f);
    m_az.assign(n, 0.0f);
    allocatePredictor();
  }
  void download(ParticleStore& s) override { s = m_s; }
  std::size_t size() const override { return m_s.size(); }
  // The host reference on the particles in place (no copy); ghosts are not kFluid.
  ProbePartial sampleProbes(const ProbeQuery& q) override { return evaluateProbes(q, m_s); }

  void buildNeighbours() override {
    Timer t(this, "keys+sort");
    computeKeys(m_tables, m_phys.grid, m_s, m_keys);
    const auto order = sortOrder(m_keys, m_s.id);
    m_s.permute(order);
    std::vector<uint32_t> sorted(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) sorted[i] = m_keys[order[i]];
    m_keys.swap(sorted);
    t.next("blocks");
    buildBlockList(m_keys, m_phys.grid.block_shift, m_opt.max_block_particles, m_blocks);
    m_piece_exporting.clear();  // no piece holds an export or is interior (covers())
    m_piece_interior.clear();
  }

  void computeFluidDensity(Pieces part) override {
    if (part == Pieces::kInterior && m_exchange_open) ownedOrder();
    Timer t(this, "density");
    if (m_phys.kernel == KernelType::kWendlandC2) densityPass(WendlandC2::make(m_phys.h), part);
    else densityPass(CubicSpline::make(m_phys.h), part);
  }
  void computeWallPressure(Pieces part) override {
    if (part == Pieces::kInterior && m_exchange_open) ownedOrder();
    Timer t(this, "density");
    if (m_phys.kernel == KernelType::kWendlandC2) wallPressureImpl(WendlandC2::make(m_phys.h), part);
    else wallPressureImpl(CubicSpline::make(m_phys.h), part);
  }

  // ---- distribution stages (backend.h; the same decisions as kernels/distribution.cu) -------
  std::size_t assignOwners(const std::vector<uint64_t>& split, int me) override {
    Timer t(this, "distribution");
    m_split = split;
    m_me = me;
    const std::size_t n = m_s.size(), ghosts = m_n_imp_fluid + m_n_imp_wall;
    computeKeys(m_tables, m_phys.grid, m_s, m_dkeys);
    m_live.assign(n, 0);
    m_mig.clear();
    const int P = int(split.size()) - 1;
    m_n_removed = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (isGhost(m_s.kind[i])) continue;
      if (m_phys.outflow_remove && m_s.kind[i] == kFluid &&
          outsideDomain(m_phys, m_s.x[i], m_s.y[i], m_s.z[i])) {
        ++m_n_removed;  // leaves the run: neither live nor a migrant
        continue;
      }
      const int r = ownerOfSortKey(split.data(), P, sortKeyHD(m_dkeys[i], m_s.id[i]));
      if (r == me) m_live[i] = 1;
      else m_mig.push_back(uint32_t(i));
    }
    m_n_owned = n - ghosts - m_mig.size() - m_n_removed;
    m_n_imp_fluid = m_n_imp_wall = 0;
    m_exp_fluid.clear();
    m_exp_wall.clear();
    m_cand.clear();
    m_cand_blocks.clear();
    m_cand_valid = m_owned_sorted = m_exchange_open = false;
    return m_mig.size();
  }
  const ParticleRecord* packMigrants() override {
    const int P = int(m_split.size()) - 1;
    m_rec.resize(m_mig.size());
    for (std::size_t k = 0; k < m_mig.size(); ++k) {
      const uint32_t i = m_mig[k];
      m_rec[k] = m_s.record(
          i, uint32_t(ownerOfSortKey(m_split.data(), P, sortKeyHD(m_dkeys[i], m_s.id[i]))));
    }
    return m_rec.data();
  }
  void appendOwned(const ParticleRecord* r, std::size_t n) override {
    appendRecords(r, n, 0u);
    m_n_owned += n;
  }
  void ownedSortKeys(std::vector<uint64_t>& out, std::vector<uint8_t>& wall) override {
    out.clear();
    wall.clear();
    for (std::size_t i = 0; i < m_s.size(); ++i)
      if (m_live[i]) {
        out.push_back(sortKeyHD(m_dkeys[i], m_s.id[i]));
        wall.push_back(baseKind(m_s.kind[i]) != kFluid);
      }
  }
  std::size_t ownedCount() const override { return m_n_owned; }
  std::size_t removedCount() const override { return m_n_removed; }
  std::size_t haloCandidates(int* lo, int* hi) override {
    Timer t(this, "distribution");
    const int P = int(m_split.size()) - 1, shift = m_phys.grid.block_shift;
    int l = P, h = -1;
    m_cand.clear();
    m_cand_blocks.clear();
    // Particles lie mostly block by block (the last sort's order): one answer per run of a block.
    uint32_t last = 0xFFFFFFFFu;
    bool cand = false;
    int a = 0, b = 0;
    for (std::size_t i = 0; i < m_s.size(); ++i) {
      if (!m_live[i]) continue;
      const uint32_t bk = blockKeyOf(m_dkeys[i], shift);
      if (bk != last) {
        last = bk;
        cand = neighbourRankSpan(m_split.data(), P, bk, shift, m_me, &a, &b);
        if (cand) m_cand_blocks.push_back(bk);
      }
      if (!cand) continue;
      m_cand.push_back(uint32_t(i));
      l = std::min(l, a);
      h = std::max(h, b);
    }
    std::sort(m_cand_blocks.begin(), m_cand_blocks.end());
    m_cand_blocks.erase(std::unique(m_cand_blocks.begin(), m_cand_blocks.end()), m_cand_blocks.end());
    m_cand_valid = true;
    *lo = m_cand.empty() ? -1 : l;
    *hi = m_cand.empty() ? -1 : h;
    return m_cand.size();
  }
  void facingBlocks(int peer, std::vector<uint32_t>& blocks) override {
    const int P = int(m_split.size()) - 1, shift = m_phys.grid.block_shift;
    blocks.clear();
    uint32_t last = 0xFFFFFFFFu;
    for (uint32_t i : m_cand) {
      const uint32_t bk = blockKeyOf(m_dkeys[i], shift);
      if (bk == last) continue;  // the run of a block: already decided
      last = bk;
      if (blockFacesRank(m_split.data(), P, bk, shift, peer)) blocks.push_back(bk);
    }
    std::sort(blocks.begin(), blocks.end());
    blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
  }
  void clearExports() override {
    m_exp_fluid.clear();
    m_exp_wall.clear();
  }
  std::pair<std::size_t, std::size_t> selectExports(
      const std::vector<uint32_t>& peer_blocks) override {
    const int shift = m_phys.grid.block_shift;
    std::size_t f = 0, w = 0;
    if (peer_blocks.empty()) return {0, 0};
    uint32_t last = 0xFFFFFFFFu;
    bool touches = false;
    for (uint32_t i : m_cand) {
      const uint32_t bk = blockKeyOf(m_dkeys[i], shift);
      if (bk != last) {
        last = bk;
        touches = blockTouchesAny(peer_blocks.data(), int(peer_blocks.size()), bk, shift);
      }
      if (!touches) continue;
      if (baseKind(m_s.kind[i]) == kFluid) m_exp_fluid.push_back(i), ++f;
      else m_exp_wall.push_back(i), ++w;
    }
    return {f, w};
  }
  const ParticleRecord* packExports() override {
    m_exchange_open = true;
    m_rec.clear();
    for (uint32_t i : m_exp_fluid) m_rec.push_back(m_s.record(i));
    for (uint32_t i : m_exp_wall) m_rec.push_back(m_s.record(i));
    return m_rec.data();
  }
  void appendGhosts(const ParticleRecord* r, std::size_t n_fluid, std::size_t n_wall) override {
    m_exchange_open = false;
    m_ghost_base = m_s.size();
    appendRecords(r, n_fluid + n_wall, kGhostFlag);
    m_n_imp_fluid = n_fluid;
    m_n_imp_wall = n_wall;
  }
  // Backend step 7a does nothing here: the host would only sort earlier, not beside anything,
  // and pay a second reordering for the merge. The owned-only order is made when a pass over
  // Pieces::kInterior asks for it during the exchange (ownedOrder).
  void sortOwned() override {}
  // The owned (live) particles alone in (key, id) order, with their block list and interior
  // pieces; the migrants that left and the particles removed go here. sortParticles merges the
  // ghosts in.
  void ownedOrder() {
    if (m_split.size() <= 2 || m_owned_sorted) return;
    Timer t(this, "keys+sort");
    const std::vector<uint32_t> perm = sortedLive();
    applyOrder(perm);
    m_dkeys = m_keys;
    m_live.assign(m_s.size(), 1);
    t.next("blocks");
    buildBlockList(m_keys, m_phys.grid.block_shift, m_opt.max_block_particles, m_blocks);
    m_piece_exporting.clear();
    markInteriorPieces();
    m_owned_sorted = true;
  }
  void sortParticles() override {
    Timer t(this, "keys+sort");
    // After sortOwned the owned particles [0, ghost base) are in order: the ghosts are sorted
    // alone and merged in (mergeSortedRuns), the same order as one sort of both.
    std::vector<uint32_t> perm;
    if (m_owned_sorted) {
      const std::size_t o = m_ghost_base, n = m_s.size();
      perm = mergeSortedRuns(m_dkeys, m_s.id, o, n);
    } else {
      perm = sortedLive();
    }
    m_owned_sorted = false;
    std::vector<uint32_t> inv = applyOrder(perm);
    m_imp.resize(m_n_imp_fluid + m_n_imp_wall);
    for (std::size_t k = 0; k < m_imp.size(); ++k) m_imp[k] = inv[m_ghost_base + k];
    const std::size_t n = m_s.size();
    m_ax.assign(n, 0.0f);
    m_ay.assign(n, 0.0f);
    m_az.assign(n, 0.0f);
    allocatePredictor();
    t.next("blocks");
    buildBlockList(m_keys, m_phys.grid.block_shift, m_opt.max_block_particles, m_blocks);
    markExportingPieces();
    markInteriorPieces();
  }
  std::size_t exportingPieces() const override {
    return std::size_t(std::count(m_piece_exporting.begin(), m_piece_exporting.end(), uint8_t(1)));
  }
  std::size_t numPieces() const override { return m_blocks.piece_start.size(); }
  std::size_t interiorPieces() const override {
    return std::size_t(std::count(m_piece_interior.begin(), m_piece_interior.end(), uint8_t(1)));
  }
  void setPassProgress(std::function<void()> f) override { m_progress = std::move(f); }
  const uint32_t* packRefresh(HaloField f, std::size_t* words) override {
    const bool wall = f == HaloField::kWallRhoP;
    const std::vector<uint32_t>& list = wall ? m_exp_wall : m_exp_fluid;
    const int w = haloFieldWords(f);
    m_words.resize(list.size() * std::size_t(w));
    if (f == HaloField::kFluidPredicted) requirePredictor("the predicted-position refresh");
    for (std::size_t k = 0; k < list.size(); ++k) {
      const uint32_t i = list[k];
      float v[4];
      if (f == HaloField::kFluidPredicted) v[0] = m_xp[i], v[1] = m_yp[i], v[2] = m_zp[i], v[3] = m_s.mass[i];
      else if (f == HaloField::kFluidPosition) v[0] = m_s.x[i], v[1] = m_s.y[i], v[2] = m_s.z[i], v[3] = m_s.mass[i];
      else v[0] = m_s.rho[i], v[1] = m_s.p[i];
      std::memcpy(&m_words[k * std::size_t(w)], v, std::size_t(w) * 4);
    }
    *words = m_words.size();
    return m_words.data();
  }
  void unpackRefresh(HaloField f, const uint32_t* in, std::size_t words) override {
    const bool wall = f == HaloField::kWallRhoP;
    const std::size_t n = wall ? m_n_imp_wall : m_n_imp_fluid, first = wall ? m_n_imp_fluid : 0;
    const int w = haloFieldWords(f);
    if (words != n * std::size_t(w))
      throw std::logic_error("cpu backend: refresh of " + std::to_string(words) + " words for " +
                             std::to_string(n) + " ghosts");
    for (std::size_t k = 0; k < n; ++k) {
      float v[4];
      std::memcpy(v, in + k * std::size_t(w), std::size_t(w) * 4);
      const uint32_t i = m_imp[first + k];
      if (f == HaloField::kFluidPredicted) {
        requirePredictor("the predicted-position refresh");
        m_xp[i] = v[0], m_yp[i] = v[1], m_zp[i] = v[2];
      } else if (f == HaloField::kFluidPosition) {
        m_s.x[i] = v[0], m_s.y[i] = v[1], m_s.z[i] = v[2], m_s.mass[i] = v[3];
      } else {
        m_s.rho[i] = v[0], m_s.p[i] = v[1];
      }
    }
  }

  StepStatus computeForces() override {
    Timer t(this, "forces+integrate");
    return forces<ForcePass::kWcsph>();
  }

  // ---- PCISPH stages (pcisph.cuh) ----------------------------------------------------------
  void setPredictorEnabled(bool on) override {
    m_predictor = on;
    allocatePredictor();
  }
  StepStatus computeNonPressureForces() override {
    Timer t(this, "forces+integrate");
    requirePredictor("computeNonPressureForces");
    return forces<ForcePass::kNonPressure>();
  }
  void predict(float dt) override {
    Timer t(this, "pcisph predict");
    requirePredictor("predict");
    const std::size_t n = m_s.size();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      Vec3 x{m_s.x[i], m_s.y[i], m_s.z[i]};
      if (m_s.kind[i] == kFluid)
        x = pcisphPredictPosition(m_phys.walls, dt, Vec3{m_ax[i], m_ay[i], m_az[i]}, x,
                                  Vec3{m_s.vx[i], m_s.vy[i], m_s.vz[i]});
      m_xp[i] = x.x, m_yp[i] = x.y, m_zp[i] = x.z;
    }
  }
  float predictedDensity(const PcisphParams& q) override {
    Timer t(this, "pcisph density");
    requirePredictor("predictedDensity");
    if (m_phys.kernel == KernelType::kWendlandC2) return predictedDensityImpl(WendlandC2::make(m_phys.h), q);
    return predictedDensityImpl(CubicSpline::make(m_phys.h), q);
  }
  StepStatus pressureForces() override {
    Timer t(this, "pcisph forces");
    requirePredictor("pressureForces");
    return forces<ForcePass::kPcisphPressure>();
  }

  StepStatus integrate(float dt) override {
    Timer t(this, "forces+integrate");
    const std::size_t n = m_s.size();
    uint32_t first_bad = std::numeric_limits<uint32_t>::max();
    // The shift of the last WCSPH force pass (PCISPH never shifts: config_checks).
    const bool shift = m_phys.shifting == Shifting::kFickian && m_shx.size() == n;
#pragma omp parallel for schedule(static) reduction(min : first_bad)
    for (std::size_t i = 0; i < n; ++i) {
      if (m_s.kind[i] != kFluid) continue;
      Vec3 x{m_s.x[i], m_s.y[i], m_s.z[i]}, v{m_s.vx[i], m_s.vy[i], m_s.vz[i]};
      if (shift)
        integrateShiftedParticle(m_phys, dt, Vec3{m_ax[i], m_ay[i], m_az[i]},
                                 Vec3{m_shx[i], m_shy[i], m_shz[i]}, x, v);
      else
        integrateParticle(m_phys.walls, dt, Vec3{m_ax[i], m_ay[i], m_az[i]}, x, v);
      m_s.x[i] = x.x, m_s.y[i] = x.y, m_s.z[i] = x.z;
      m_s.vx[i] = v.x, m_s.vy[i] = v.y, m_s.vz[i] = v.z;
      if (guardFlags(i) != 0) first_bad = std::min(first_bad, uint32_t(i));
    }
    StepStatus st;
    if (first_bad != std::numeric_limits<uint32_t>::max()) describe(first_bad, st);
    return st;
  }

  std::vector<uint32_t> surfaceParticles() override {
    Timer t(this, "surface");
    std::vector<uint8_t> flag(m_s.size(), 0);
    const auto& B = m_blocks;
    const int np = int(B.piece_start.size());
#pragma omp parallel for schedule(dynamic, 16)
    for (int pc = 0; pc < np; ++pc) {
      uint32_t rb[27], re[27];
      ranges(pc, rb, re);
      for (uint32_t i = B.piece_start[pc]; i < B.piece_start[pc] + B.piece_count[pc]; ++i) {
        if (m_s.kind[i] != kFluid) continue;
        const Vec3 xi{m_s.x[i], m_s.y[i], m_s.z[i]};
        Vec3 off{0, 0, 0};
        float msum = 0;
        int count = 0;
        for (int t = 0; t < 27; ++t)
          for (uint32_t j = rb[t]; j < re[t]; ++j) {
            if (baseKind(m_s.kind[j]) != kFluid) continue;
            const Vec3 d = Vec3{m_s.x[j], m_s.y[j], m_s.z[j]} - xi;
            const float r2 = norm2(d);
            if (r2 >= m_phys.support2) continue;
            off += m_s.mass[j] * d;
            msum += m_s.mass[j];
            count += (j != i);
          }
        flag[i] = isSurface(m_surf, m_phys.h, off, msum, count) ? 1 : 0;
      }
    }
    std::vector<uint32_t> out;
    for (std::size_t i = 0; i < flag.size(); ++i)
      if (flag[i]) out.push_back(uint32_t(i));
    return out;
  }

  BlockList blockList() override { return m_blocks; }

  NeighbourStats neighbourStats() override {
    const auto& B = m_blocks;
    const int np = int(B.piece_start.size());
    double nsum = 0, csum = 0, nf = 0;
#pragma omp parallel for schedule(dynamic, 16) reduction(+ : nsum, csum, nf)
    for (int pc = 0; pc < np; ++pc) {
      uint32_t rb[27], re[27];
      ranges(pc, rb, re);
      for (uint32_t i = B.piece_start[pc]; i < B.piece_start[pc] + B.piece_count[pc]; ++i) {
        if (m_s.kind[i] != kFluid) continue;
        nf += 1;
        for (int t = 0; t < 27; ++t) {
          csum += re[t] - rb[t];
          for (uint32_t j = rb[t]; j < re[t]; ++j) {
            const float r2 = norm2(Vec3{m_s.x[j] - m_s.x[i], m_s.y[j] - m_s.y[i],
                                        m_s.z[j] - m_s.z[i]});
            nsum += (j != i && r2 < m_phys.support2);
          }
        }
      }
    }
    NeighbourStats st;
    if (nf > 0) {
      st.mean_neighbours = nsum / nf;
      st.mean_candidates = csum / nf;
      st.mean_staged = st.mean_candidates;  // every candidate is tested
    }
    return st;
  }

  std::size_t memoryBytes() const override {
    const std::size_t n = m_s.size();
    // PCISPH adds the predicted positions and the non-pressure accelerations: 24 B; the
    // continuity equation the densities before the pass: 4 B.
    return n * (10 * 4 + 3 * 4 + 4 + (m_predictor ? 6 * 4 : 0) +
                (continuityDensity(m_phys.density_rate) ? 4 : 0)) +
           m_blocks.block_keys.size() * 8 + m_blocks.piece_start.size() * 12;
  }
  std::map<std::string, double> stageTimesMs() const override { return m_times; }
  void resetStageTimes() override { m_times.clear(); }

 private:
  // Wall-clock stage timer (only when stage timing is on).
  struct Timer {
    CpuBackend* b;
    std::string stage;
    std::chrono::steady_clock::time_point t0;
    Timer(CpuBackend* be, std::string s) : b(be), stage(std::move(s)) {
      t0 = std::chrono::steady_clock::now();
    }
    void next(std::string s) {
      stop();
      stage = std::move(s);
      t0 = std::chrono::steady_clock::now();
    }
    void stop() {
      if (!b->m_opt.stage_timing) return;
      b->m_times[stage] +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    ~Timer() { stop(); }
  };

  // Records appended to the store (kind | kind_or), live, with their keys.
  void appendRecords(const ParticleRecord* r, std::size_t n, uint32_t kind_or) {
    for (std::size_t k = 0; k < n; ++k) {
      m_s.pushRecord(r[k], kind_or);
      const std::size_t i = m_s.size() - 1;
      m_dkeys.push_back(particleKey(m_tables, m_phys.grid, Vec3{m_s.x[i], m_s.y[i], m_s.z[i]}));
      m_live.push_back(1);
    }
  }

  void ranges(int piece, uint32_t* rb, uint32_t* re) const {
    const auto& B = m_blocks;
    const uint32_t bk = B.block_keys[B.piece_block[piece]];
    for (int t = 0; t < 27; ++t)
      neighbourRange(B.block_keys.data(), B.block_start.data(), int(B.block_keys.size()), bk,
                     m_phys.grid.block_shift, t, rb[t], re[t]);
  }

  // The live particles in (key, id) order: perm[k] = the index that goes to place k.
  std::vector<uint32_t> sortedLive() const {
    std::vector<uint32_t> live, keys, ids;
    for (std::size_t i = 0; i < m_s.size(); ++i)
      if (m_live[i]) live.push_back(uint32_t(i)), keys.push_back(m_dkeys[i]);
    ids.resize(live.size());
    for (std::size_t k = 0; k < live.size(); ++k) ids[k] = m_s.id[live[k]];
    const auto order = sortOrder(keys, ids);
    std::vector<uint32_t> perm(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) perm[k] = live[order[k]];
    return perm;
  }
  // Particles, sorted keys (m_keys) and export lists to the order perm; returns the inverse
  // (old index -> new index) for the other lists.
  std::vector<uint32_t> applyOrder(const std::vector<uint32_t>& perm) {
    std::vector<uint32_t> inv(m_s.size(), 0);
    m_keys.resize(perm.size());
    for (std::size_t k = 0; k < perm.size(); ++k) {
      m_keys[k] = m_dkeys[perm[k]];
      inv[perm[k]] = uint32_t(k);
    }
    m_s.permute(perm);
    for (auto& e : m_exp_fluid) e = inv[e];
    for (auto& e : m_exp_wall) e = inv[e];
    return inv;
  }
  // Pieces no ghost can reach (Pieces::kInterior): their block's 27 neighbours meet no other
  // rank's key range. haloCandidates answered that for every owned block (the candidate blocks
  // are the others); a piece of ghosts lies in another rank's range. None on one rank, or before
  // this step's candidates (a rebalance's sort).
  void markInteriorPieces() {
    const auto& B = m_blocks;
    m_piece_interior.clear();
    if (m_split.size() <= 2 || !m_cand_valid) return;
    m_piece_interior.assign(B.piece_start.size(), 0);
    for (std::size_t pc = 0; pc < B.piece_start.size(); ++pc)
      m_piece_interior[pc] =
          !isGhost(m_s.kind[B.piece_start[pc]]) &&
          !std::binary_search(m_cand_blocks.begin(), m_cand_blocks.end(),
                              B.block_keys[B.piece_block[pc]]);
  }
  // Pieces holding an export of either list (after the compacting sort), for split passes.
  void markExportingPieces() {
    const auto& B = m_blocks;
    const uint32_t np = uint32_t(B.piece_start.size());
    m_piece_exporting.assign(np, 0);
    if (np > 0)
      for (const auto* list : {&m_exp_fluid, &m_exp_wall})
        for (uint32_t e : *list) m_piece_exporting[pieceOfIndex(B.piece_start.data(), np, e)] = 1;
  }
  // Thread 0 of a pass, every 16 pieces: lets the refresh in flight progress (setPassProgress).
  void progress(int pc) const {
    if (m_progress && (pc & 15) == 0 && omp_get_thread_num() == 0) m_progress();
  }
  bool covers(Pieces part, int pc) const {
    const std::size_t k = std::size_t(pc);
    const bool exporting = k < m_piece_exporting.size() && m_piece_exporting[k] != 0;
    const bool interior = k < m_piece_interior.size() && m_piece_interior[k] != 0;
    switch (part) {
      case Pieces::kAll: return true;
      case Pieces::kExporting: return exporting;
      case Pieces::kRest: return !exporting;
      case Pieces::kInterior: return interior;
      case Pieces::kBorderRest: return !exporting && !interior;
    }
    return false;
  }

  // The loop of the density-type passes: every particle of exactly `kind` in the pieces of
  // `part`, with its piece's 27 neighbour ranges, on OpenMP threads (dynamic: pieces differ in
  // work): body(i, rb, re). A piece without such a particle skips the ranges.
  template <class Body>
  void forParticlesOfKind(Pieces part, uint32_t kind, const Body& body) {
    const auto& B = m_blocks;
    const int np = int(B.piece_start.size());
#pragma omp parallel for schedule(dynamic, 16)
    for (int pc = 0; pc < np; ++pc) {
      progress(pc);
      if (!covers(part, pc)) continue;
      const uint32_t end = B.piece_start[pc] + B.piece_count[pc];
      uint32_t i = B.piece_start[pc];
      while (i < end && m_s.kind[i] != kind) ++i;
      if (i == end) continue;
      uint32_t rb[27], re[27];
      ranges(pc, rb, re);
      for (; i < end; ++i)
        if (m_s.kind[i] == kind) body(i, rb, re);
    }
  }

  // The fluid density pass: summation, or the continuity equation with the density rate (and
  // diffusion) of kernels/density_rate.cuh as a template parameter, so that a scene without a
  // term does not compute it.
  template <class K>
  void densityPass(const K& k, Pieces part) {
    switch (m_phys.density_rate) {
      case DensityRate::kContinuity: return continuityImpl<DensityRate::kContinuity>(k, part);
      case DensityRate::kMolteni: return continuityImpl<DensityRate::kMolteni>(k, part);
      case DensityRate::kFourtakas: return continuityImpl<DensityRate::kFourtakas>(k, part);
      case DensityRate::kSummation: break;
    }
    if (m_phys.wall_density == WallDensity::kExtrapolated) densityImpl<true>(k, part);
    else densityImpl<false>(k, part);
  }

  // rho_i += dt drho_i/dt over the owned fluid, from the neighbours' densities of before the
  // pass (m_rho_prev: the first part of a split pass keeps them for the second).
  template <DensityRate kRate, class K>
  void continuityImpl(const K& k, Pieces part) {
    // (No interior part: it would run on the owned-only order, which the merge then changes.)
    if (part == Pieces::kInterior)
      throw std::logic_error("cpu backend: the continuity density has no interior pass");
    if (part == Pieces::kAll || part == Pieces::kExporting) m_rho_prev = m_s.rho;
    else if (m_rho_prev.size() != m_s.size())
      throw std::logic_error("cpu backend: the rest of a split density pass before its first part");
    const float dt = densityStep();
    forParticlesOfKind(part, kFluid, [&](uint32_t i, const uint32_t* rb, const uint32_t* re) {
      const Vec3 xi{m_s.x[i], m_s.y[i], m_s.z[i]}, vi{m_s.vx[i], m_s.vy[i], m_s.vz[i]};
      const float rho_i = m_rho_prev[i];
      float d = 0.0f;
      for (int t = 0; t < 27; ++t)
        for (uint32_t j = rb[t]; j < re[t]; ++j) {
          const Vec3 r = xi - Vec3{m_s.x[j], m_s.y[j], m_s.z[j]};
          const float r2 = norm2(r);
          if (r2 >= m_phys.support2) continue;
          const bool fluid_j = baseKind(m_s.kind[j]) == kFluid;
          const Vec3 vj = fluid_j ? Vec3{m_s.vx[j], m_s.vy[j], m_s.vz[j]} : Vec3{0, 0, 0};
          d += pairDensityRate<kRate>(m_phys, vi, rho_i, r, k.gradFactor(r2), vj, m_s.mass[j],
                                      m_rho_prev[j], fluid_j);
        }
      const float rho = integrateDensity(rho_i, d, dt);
      m_s.rho[i] = rho;
      m_s.p[i] = m_phys.eos.pressure(rho);
    });
  }

  // kWalls: sph.wall_density = "extrapolated" (pair_terms.cuh): walls summed apart, then the
  // fluid sum normalised; false is the summation over every neighbour.
  template <bool kWalls, class K>
  void densityImpl(const K& k, Pieces part) {
    forParticlesOfKind(part, kFluid, [&](uint32_t i, const uint32_t* rb, const uint32_t* re) {
      const float xi = m_s.x[i], yi = m_s.y[i], zi = m_s.z[i];
      float rho = 0.0f;
      WallDensitySums walls;
      for (int t = 0; t < 27; ++t)
        for (uint32_t j = rb[t]; j < re[t]; ++j) {
          const float dx = xi - m_s.x[j], dy = yi - m_s.y[j], dz = zi - m_s.z[j];
          const float r2 = dx * dx + dy * dy + dz * dz;
          if (!(r2 < m_phys.support2)) continue;
          if (kWalls && baseKind(m_s.kind[j]) != kFluid)
            wallDensityTerm(k, m_phys, walls, m_s.mass[j], Vec3{dx, dy, dz}, r2);
          else
            rho += densityTerm(k, m_s.mass[j], r2);
        }
      if (kWalls) rho = extrapolatedWallDensity(rho, walls);
      m_s.rho[i] = rho;
      m_s.p[i] = m_phys.eos.pressure(rho);
    });
  }

  // Second pass, owned boundary particles only: wall pressure from the fluid just computed.
  template <class K>
  void wallPressureImpl(const K& k, Pieces part) {
    // kBoundary exactly: fluid and ghosts (kGhostFlag) are not computed here.
    forParticlesOfKind(part, kBoundary, [&](uint32_t i, const uint32_t* rb, const uint32_t* re) {
      const Vec3 xb{m_s.x[i], m_s.y[i], m_s.z[i]};
      WallSums acc;
      for (int t = 0; t < 27; ++t)
        for (uint32_t j = rb[t]; j < re[t]; ++j) {
          if (baseKind(m_s.kind[j]) != kFluid) continue;
          const Vec3 r = xb - Vec3{m_s.x[j], m_s.y[j], m_s.z[j]};
          const float r2 = norm2(r);
          if (r2 < m_phys.support2) wallPressureTerm(k, m_phys, acc, r, r2, m_s.p[j], m_s.rho[j]);
        }
      const float p = wallPressure(m_phys, acc);
      m_s.p[i] = p;
      m_s.rho[i] = m_phys.eos.density(p);
    });
  }

  // The three force passes: WCSPH (pressure + viscosity + gravity), the PCISPH non-pressure
  // pass (viscosity + gravity, kept in m_anp), and the PCISPH pressure pass (rest density,
  // added to m_anp). Kernel and viscosity are template parameters, chosen once per pass.
  enum class ForcePass { kWcsph, kNonPressure, kPcisphPressure };

  template <ForcePass kPass>
  StepStatus forces() {
    const bool visc = kPass != ForcePass::kPcisphPressure && viscosityOn(m_phys);
    if (m_phys.kernel == KernelType::kWendlandC2) return forcesOf<kPass>(WendlandC2::make(m_phys.h), visc);
    return forcesOf<kPass>(CubicSpline::make(m_phys.h), visc);
  }
  template <ForcePass kPass, class K>
  StepStatus forcesOf(const K& k, bool visc) {
    if (kPass == ForcePass::kWcsph && m_phys.shifting == Shifting::kFickian)
      return visc ? forcesImpl<kPass, true, true>(k) : forcesImpl<kPass, false, true>(k);
    return visc ? forcesImpl<kPass, true, false>(k) : forcesImpl<kPass, false, false>(k);
  }

  // kShift: sph.shifting = "fickian" (shifting.cuh): the concentration gradient summed beside
  // the accelerations, kept for integrate.
  template <ForcePass kPass, bool kVisc, bool kShift, class K>
  StepStatus forcesImpl(const K& k) {
    constexpr bool kPressure = kPass != ForcePass::kNonPressure;
    constexpr bool kPcisph = kPass != ForcePass::kWcsph;
    const float inv_rho0 = m_phys.eos.inv_rho0;
    const auto& B = m_blocks;
    const int np = int(B.piece_start.size());
    float vmax2 = 0.0f, amax2 = 0.0f;
    if (kShift) {
      for (auto* v : {&m_shx, &m_shy, &m_shz}) v->assign(m_s.size(), 0.0f);
    }
#pragma omp parallel for schedule(dynamic, 16) reduction(max : vmax2, amax2)
    for (int pc = 0; pc < np; ++pc) {
      uint32_t rb[27], re[27];
      ranges(pc, rb, re);
      for (uint32_t i = B.piece_start[pc]; i < B.piece_start[pc] + B.piece_count[pc]; ++i) {
        if (m_s.kind[i] != kFluid) {
          m_ax[i] = m_ay[i] = m_az[i] = 0.0f;
          if (kPass == ForcePass::kNonPressure) m_axn[i] = m_ayn[i] = m_azn[i] = 0.0f;
          continue;
        }
        ForceSelf self;
        self.x = Vec3{m_s.x[i], m_s.y[i], m_s.z[i]};
        self.v = Vec3{m_s.vx[i], m_s.vy[i], m_s.vz[i]};
        self.rho = kPass == ForcePass::kPcisphPressure ? m_phys.eos.rho0 : m_s.rho[i];
        self.inv_rho = kPass == ForcePass::kPcisphPressure ? inv_rho0 : 1.0f / self.rho;
        self.p = m_s.p[i];
        Vec3 a = kPass == ForcePass::kPcisphPressure ? Vec3{m_axn[i], m_ayn[i], m_azn[i]}
                                                     : m_phys.gravity;
        ShiftSums shift;
        if (kPressure || kVisc) {
          for (int t = 0; t < 27; ++t)
            for (uint32_t j = rb[t]; j < re[t]; ++j) {
              const bool bnd = baseKind(m_s.kind[j]) != kFluid;
              const Vec3 xj{m_s.x[j], m_s.y[j], m_s.z[j]};
              if (kShift) {
                const Vec3 r = self.x - xj;
                const float r2 = norm2(r);
                if (r2 < m_phys.support2)
                  shiftingTerm(k, m_phys, shift, r, r2, k.gradFactor(r2), m_s.mass[j]);
              }
              const Vec3 vj = bnd ? Vec3{0, 0, 0} : Vec3{m_s.vx[j], m_s.vy[j], m_s.vz[j]};
              // PCISPH: walls carry the rest density; its pressure pass uses rho0 throughout.
              const float inv_rho_j = kPass == ForcePass::kPcisphPressure ? inv_rho0
                                      : (kPcisph && bnd)                 ? inv_rho0
                                                                          : 1.0f / m_s.rho[j];
              const float pj = m_s.p[j];
              a += pairAccelerationT<K, kPressure, kVisc>(k, m_phys, self, xj, vj, m_s.mass[j],
                                                          inv_rho_j, pj);
            }
        }
        m_ax[i] = a.x;
        m_ay[i] = a.y;
        m_az[i] = a.z;
        if (kShift) {
          const Vec3 gc = shiftGradient(m_phys, shift);
          m_shx[i] = gc.x, m_shy[i] = gc.y, m_shz[i] = gc.z;
        }
        if (kPass == ForcePass::kNonPressure) m_axn[i] = a.x, m_ayn[i] = a.y, m_azn[i] = a.z;
        vmax2 = std::max(vmax2, norm2(self.v));
        amax2 = std::max(amax2, norm2(a));
      }
    }
    StepStatus st;
    st.max_speed = std::sqrt(vmax2);
    st.max_accel = std::sqrt(amax2);
    return st;
  }

  // PCISPH: rho*_i over the step's neighbour blocks at the predicted positions, the pressure
  // correction, and the largest relative compression of a fluid particle.
  template <class K>
  float predictedDensityImpl(const K& k, const PcisphParams& q) {
    const auto& B = m_blocks;
    const int np = int(B.piece_start.size());
    float err = 0.0f;
#pragma omp parallel for schedule(dynamic, 16) reduction(max : err)
    for (int pc = 0; pc < np; ++pc) {
      uint32_t rb[27], re[27];
      ranges(pc, rb, re);
      for (uint32_t i = B.piece_start[pc]; i < B.piece_start[pc] + B.piece_count[pc]; ++i) {
        if (m_s.kind[i] != kFluid) continue;
        const float xi = m_xp[i], yi = m_yp[i], zi = m_zp[i];
        float rho = 0.0f;
        for (int t = 0; t < 27; ++t)
          for (uint32_t j = rb[t]; j < re[t]; ++j) {
            const float dx = xi - m_xp[j], dy = yi - m_yp[j], dz = zi - m_zp[j];
            const float r2 = dx * dx + dy * dy + dz * dz;
            if (r2 < m_phys.support2) rho += densityTerm(k, m_s.mass[j], r2);
          }
        m_s.rho[i] = rho;
        m_s.p[i] = pcisphPressure(q, m_s.p[i], rho);
        err = std::max(err, pcisphDensityError(q, rho));
      }
    }
    return err;
  }

  void allocatePredictor() {
    const std::size_t n = m_predictor ? m_s.size() : 0;
    for (auto* v : {&m_xp, &m_yp, &m_zp, &m_axn, &m_ayn, &m_azn}) {
      v->assign(n, 0.0f);
      if (!m_predictor) v->shrink_to_fit();
    }
  }
  void requirePredictor(const char* what) const {
    if (!m_predictor)
      throw std::logic_error(std::string("cpu backend: ") + what +
                             " needs setPredictorEnabled(true) (PCISPH)");
  }

  uint32_t guardFlags(std::size_t i) const {
    return sph::guardFlags(m_phys, Vec3{m_s.x[i], m_s.y[i], m_s.z[i]},
                           Vec3{m_s.vx[i], m_s.vy[i], m_s.vz[i]}, m_s.rho[i]);
  }

  void describe(uint32_t i, StepStatus& st) const {
    st.flags = guardFlags(i);
    st.particle_index = i;
    st.particle_id = m_s.id[i];
    if (st.flags & kStatusNaN) st.value = std::numeric_limits<float>::quiet_NaN();
    else if (st.flags & kStatusEscaped) st.value = 0.0f;
    else st.value = m_s.rho[i];
  }

  BackendOptions m_opt;
  MortonTables m_tables;
  PhysicsParams m_phys{};
  SurfaceParams m_surf{};
  ParticleStore m_s;
  std::vector<float> m_ax, m_ay, m_az;
  bool m_predictor = false;                 // PCISPH arrays allocated
  std::vector<float> m_xp, m_yp, m_zp;      // predicted positions x* (walls: their own)
  std::vector<float> m_axn, m_ayn, m_azn;   // non-pressure accelerations of the step
  std::vector<float> m_rho_prev;            // continuity: densities before the fluid pass
  std::vector<float> m_shx, m_shy, m_shz;   // shifting: grad C of the last force pass
  std::vector<uint32_t> m_keys;
  BlockList m_blocks;
  // Distribution stages: splitters, keys and live flags before the sort, migrant, candidate,
  // export and ghost (import) lists, and the host buffers handed out.
  std::vector<uint64_t> m_split;
  int m_me = 0;
  std::vector<uint32_t> m_dkeys;
  std::vector<uint8_t> m_live;
  std::vector<uint32_t> m_mig, m_cand, m_exp_fluid, m_exp_wall, m_imp;
  std::vector<uint8_t> m_piece_exporting;  // per piece: holds an export (split passes); empty: none
  std::vector<uint8_t> m_piece_interior;   // per piece: no ghost can reach it; empty: none
  bool m_owned_sorted = false;             // ownedOrder ran: [0, ghost base) in (key, id) order
  bool m_exchange_open = false;            // between packExports and appendGhosts
  std::vector<uint32_t> m_cand_blocks;     // this step's candidate blocks, sorted (haloCandidates)
  bool m_cand_valid = false;               // haloCandidates ran this step
  std::function<void()> m_progress;
  std::size_t m_n_owned = 0, m_ghost_base = 0, m_n_imp_fluid = 0, m_n_imp_wall = 0;
  std::size_t m_n_removed = 0;  // fluid dropped by the last assignOwners (domain.outflow)
  std::vector<ParticleRecord> m_rec;
  std::vector<uint32_t> m_words;
  std::map<std::string, double> m_times;
};

}  // namespace

std::unique_ptr<Backend> makeCpuBackend(const BackendOptions& opt) {
  return std::make_unique<CpuBackend>(opt);
}

}  // namespace sph
