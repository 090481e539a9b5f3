#include "solver/solver.h"

#include <fmt/format.h>

#include "backend/cpu/cpu_neighbours.h"
#include "core/log.h"
#include "core/mpi_check.h"
#include "core/run_checks.h"
#include "pcisph.cuh"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace sph {

void computeBoundaryMasses(ParticleStore& s, const PhysicsParams& phys, double rest_density) {
  // Boundary particles that still have no mass (walls thinner than the support radius):
  // Akinci et al. 2012, eq. 4: psi_b = rho0 V_b with V_b = 1 / sum_k W_bk over boundary
  // neighbours. The CPU backend's density pass over the boundary particles alone, each given
  // unit mass and treated as fluid, yields exactly sum_k W_bk.
  ParticleStore b;
  std::vector<std::size_t> where;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kBoundary || s.mass[i] > 0.0f) continue;  // thick walls keep lattice mass
    b.push(s.x[i], s.y[i], s.z[i], 0, 0, 0, 1.0f, kFluid);
    b.id.back() = uint32_t(where.size());
    where.push_back(i);
  }
  if (where.empty()) return;
  BackendOptions opt;
  auto cpu = makeCpuBackend(opt);
  PhysicsParams p = phys;
  p.eos.clamp_negative = true;
  p.density_rate = DensityRate::kSummation;  // the sum is what this pass is for
  cpu->setParams(p, SurfaceParams{0.0f, 0});
  cpu->upload(b);
  cpu->buildNeighbours();
  cpu->computeDensity();
  cpu->download(b);
  for (std::size_t k = 0; k < b.size(); ++k)
    s.mass[where[b.id[k]]] = float(rest_density / double(b.rho[k]));
}

double cflTimeStep(const PhysicsParams& P, double cfl, double dt_max, float max_speed,
                   float max_accel) {
  // Acoustic CFL (Monaghan 1992) and the force criterion dt <= 0.25 sqrt(h / |a|_max).
  double dt = cfl * double(P.h) / (double(P.c0) + double(max_speed));
  if (max_accel > 0) dt = std::min(dt, 0.25 * std::sqrt(double(P.h) / double(max_accel)));
  return std::min(dt, dt_max);
}

double pcisphTimeStep(const PhysicsParams& P, double cfl, double dt_max, float max_speed,
                      float max_accel) {
  double dt = dt_max;
  if (max_speed > 0) dt = std::min(dt, cfl * double(P.h) / double(max_speed));
  if (max_accel > 0) dt = std::min(dt, 0.25 * std::sqrt(double(P.h) / double(max_accel)));
  return dt;
}

Simulation::Simulation(Scene scene, std::unique_ptr<Backend> backend, int)
    : Simulation(MPI_COMM_NULL, std::move(scene), std::move(backend)) {}

Simulation::Simulation(MPI_Comm comm, Scene scene, std::unique_ptr<Backend> backend)
    : m_scene(std::move(scene)),
      m_backend(std::move(backend)),
      m_domain(std::make_unique<Domain>(comm)) {
  m_pcisph = m_scene.cfg.solver == "pcisph";
  if (!m_scene.nozzles.empty()) fillMortonTables(m_tables);
}

Simulation::~Simulation() = default;

void Simulation::restore(ParticleStore particles, double time, long long step, double last_dt,
                         double dt_limit, const EmitterState* emitters, std::uint64_t removed) {
  if (m_initialised) throw std::logic_error("Simulation::restore: call it before initialise()");
  if (emitters) {
    if (emitters->layers.size() != m_scene.cfg.emitters.size())
      throw std::invalid_argument(fmt::format(
          "Simulation::restore: the saved state has {} emitter(s), the scene {}",
          emitters->layers.size(), m_scene.cfg.emitters.size()));
    m_emit = *emitters;
    m_emit_restored = true;
  }
  m_removed = removed;
  m_scene.particles = std::move(particles);
  m_time = time;
  m_step = step;
  m_dt = last_dt;
  m_dt_limit = dt_limit;
  m_restored = true;
}

void Simulation::initialise() {
  // Every rank holds the same whole scene (or saved state); the emitters start after its ids.
  if (!m_emit_restored) {
    m_emit = initialEmitterState(m_scene);
    for (uint32_t id : m_scene.particles.id)
      m_emit.next_id = std::max<uint64_t>(m_emit.next_id, uint64_t(id) + 1);
  }
  m_count = m_scene.particles.size();
  m_domain->setOpen(m_scene.cfg.openScene());
  // Boundary masses come out identical on every rank.
  if (!m_restored)
    computeBoundaryMasses(m_scene.particles, m_scene.phys, m_scene.cfg.rest_density);
  m_backend->setParams(m_scene.phys, m_scene.surf);
  if (m_pcisph) {
    m_backend->setPredictorEnabled(true);
    const PhysicsParams& P = m_scene.phys;
    const double dx = m_scene.cfg.spacing;
    m_grad_square_sum = P.kernel == KernelType::kWendlandC2
                            ? latticeGradSquareSum(WendlandC2::make(P.h), P.h, dx)
                            : latticeGradSquareSum(CubicSpline::make(P.h), P.h, dx);
  }
  if (m_domain->distributed()) {
    // A slice of the scene per rank, then key ranges balanced over all of them; the first
    // redistribute moves every particle to its owner.
    const ParticleStore& all = m_scene.particles;
    const std::size_t n = all.size(), r = std::size_t(rank()), p = std::size_t(ranks());
    ParticleStore part;  // the slice alone (no copy of the whole scene)
    for (std::size_t i = n * r / p; i < n * (r + 1) / p; ++i) part.pushRecord(all.record(i));
    MortonTables tables;
    fillMortonTables(tables);
    std::vector<uint32_t> keys;
    computeKeys(tables, m_scene.phys.grid, part, keys);
    std::vector<SortKey> sk(keys.size());
    std::vector<uint8_t> wall(keys.size());
    for (std::size_t i = 0; i < keys.size(); ++i) {
      sk[i] = sortKey(keys[i], part.id[i]);
      wall[i] = baseKind(part.kind[i]) != kFluid;
    }
    m_domain->setWallWeight(m_scene.cfg.wall_weight);
    m_domain->setOverlap(m_scene.cfg.overlap_exchange);
    m_domain->balance(sk, wall);
    m_backend->upload(part);
  } else {
    m_backend->upload(m_scene.particles);
  }
  m_scene.particles = ParticleStore{};  // the particles live in the backend from now on
  prepareForces();
  m_initialised = true;
  m_forces_ready = true;
}

StepStatus Simulation::globalMotion(StepStatus st) const {
  float m[2] = {st.max_speed, st.max_accel};
  m_domain->maxAll(m, 2);
  st.max_speed = m[0];
  st.max_accel = m[1];
  return st;
}

void Simulation::prepareForces() {
  Domain& d = *m_domain;
  // WCSPH with the summed density: the fluid density of the pieces no ghost reaches runs while
  // the ghost records are exchanged (it reads positions and masses only, which the merge of the
  // ghosts then carries over). The continuity density reads the densities of before the pass
  // in the order of the step, and PCISPH predicts positions first: they keep the refresh split.
  // distribution.interior_during_exchange = auto: only where the backend's passes run beside
  // the host (CUDA: the host tests the messages while the device computes; 2 ranks on one H100
  // under MPS at 4M fluid: 12.68 ms per step against 13.18 without). On CPU ranks the calling
  // thread computes the interior itself and the messages wait (0.88-0.94x the steps/s).
  const std::string& mode = m_scene.cfg.interior_during_exchange;
  const bool early = mode == "on" || (mode == "auto" && m_backend->passesBesideHost());
  std::function<void()> interior;
  if (early && !m_pcisph &&
      m_scene.phys.density_rate == DensityRate::kSummation)
    interior = [this] { m_backend->computeFluidDensity(Pieces::kInterior); };
  if (d.open()) {
    // Open scene: the emitters' layers due now join, what left the domain goes (counted).
    Domain::Arrivals arrivals;
    if (!m_scene.nozzles.empty())
      emitLayers(m_scene, m_tables, m_time, m_step, m_emit, arrivals);
    const uint64_t before = d.removedLocal();
    m_interior_early =
        d.redistribute(*m_backend, m_scene.cfg.rebalance_threshold, m_step, &arrivals, interior);
    uint64_t gone = d.removedLocal() - before;
    if (m_scene.phys.outflow_remove) gone = uint64_t(d.sumAll((long long)gone));
    m_removed += gone;
    m_count = m_count + arrivals.records.size() - gone;
  } else {
    m_interior_early =
        d.redistribute(*m_backend, m_scene.cfg.rebalance_threshold, m_step, nullptr, interior);
  }
  if (m_pcisph) {
    // rho(t) for the viscosity term, keeping the pressure (warm start): the predicted-density
    // pass at x* = x with no correction (x* of a ghost is its x too: no refresh needed).
    m_backend->predict(0.0f);
    PcisphParams none{0.0f, m_scene.phys.eos.rho0, m_scene.phys.eos.inv_rho0, 1.0f};
    m_backend->predictedDensity(none);
    d.refresh(*m_backend, HaloField::kFluidRhoP);
    m_status = globalMotion(m_backend->computeNonPressureForces());
  } else {
    // The continuity density advances here, by the step that brought x and v (solver.h).
    m_backend->setDensityStep(float(m_dt));
    passThenRefresh(&Backend::computeFluidDensity, HaloField::kFluidRhoP,
                    m_interior_early ? Pieces::kBorderRest : Pieces::kRest);
    passThenRefresh(&Backend::computeWallPressure, HaloField::kWallRhoP);
    m_status = globalMotion(m_backend->computeForces());
  }
}

void Simulation::passThenRefresh(void (Backend::*pass)(Pieces), HaloField f, Pieces rest) {
  // Split around the refresh when the domain overlaps (domain.h): the exporting pieces, then
  // the rest while the refresh is in flight. Per-particle results do not depend on the split.
  Backend& b = *m_backend;
  Domain& d = *m_domain;
  if (!d.overlap()) {
    (b.*pass)(Pieces::kAll);
    d.refresh(b, f);
    return;
  }
  (b.*pass)(Pieces::kExporting);
  d.refresh(b, f, [&] { (b.*pass)(rest); });
}

void Simulation::prepareStep() {
  if (!m_initialised) initialise();
  if (!m_forces_ready) prepareForces();
  m_forces_ready = true;
}

void Simulation::step() {
  if (!m_initialised) initialise();
  if (!m_forces_ready) prepareForces();
  m_forces_ready = false;
  if (m_pcisph) stepPcisph();
  else stepWcsph();
}

void Simulation::checkDt(double acoustic, double flow) const {
  // A step that does not advance time (or an absurd number of steps) is an error naming what
  // set dt (core/run_checks.h); dt is a global decision, so every rank throws the same.
  const SceneConfig& c = m_scene.cfg;
  const double force = m_status.max_accel > 0
                           ? 0.25 * std::sqrt(double(m_scene.phys.h) / double(m_status.max_accel))
                           : c.dt_max;
  std::string cause;
  if (m_dt >= c.dt_max) cause = fmt::format("time.dt_max = {:.3g} s", c.dt_max);
  else if (force <= std::min(acoustic, flow))
    cause = fmt::format("the force bound 0.25 sqrt(h / |a|max) with |a|max = {:.3g} m/s^2",
                        double(m_status.max_accel));
  else if (acoustic <= flow)
    cause = fmt::format("the acoustic CFL time.cfl h / (c0 + |v|max) with c0 = {:.3g} m/s",
                        double(m_scene.phys.c0));
  else
    cause = fmt::format("the flow CFL time.cfl h / |v|max with |v|max = {:.3g} m/s",
                        double(m_status.max_speed));
  const std::string why = timeAdvanceProblem(m_time, m_dt, c.end_time, m_step, c.max_steps, cause);
  if (!why.empty()) throw SimulationError(why, m_step + 1, 0xffffffffu);
}

void Simulation::stepWcsph() {
  m_dt = cflTimeStep(m_scene.phys, m_scene.cfg.cfl, m_scene.cfg.dt_max, m_status.max_speed,
                     m_status.max_accel);
  checkDt(m_scene.cfg.cfl * double(m_scene.phys.h) /
              (double(m_scene.phys.c0) + double(m_status.max_speed)),
          m_scene.cfg.dt_max);
  const StepStatus g = m_backend->integrate(float(m_dt));
  finishStep(g);
}

void Simulation::stepPcisph() {
  const SceneConfig& c = m_scene.cfg;
  // dt from the state at the start of the step only (the velocities and the non-pressure
  // accelerations) and the adaptive limit carried from the previous step (checkpointed), so
  // that a restart continues bitwise.
  const double dt_bound =
      pcisphTimeStep(m_scene.phys, c.cfl, c.dt_max, m_status.max_speed, m_status.max_accel);
  const bool adapt = c.adaptive_dt;
  m_dt = adapt && m_dt_limit > 0 ? std::min(dt_bound, m_dt_limit) : dt_bound;
  // Below the weakly compressible (acoustic) step a retry is pointless: WCSPH would be cheaper,
  // and an error the step cannot shrink is one the state already carries.
  const double dt_floor = std::min(
      dt_bound, cflTimeStep(m_scene.phys, c.cfl, c.dt_max, m_status.max_speed, m_status.max_accel));
  PcisphParams q;
  q.rho0 = m_scene.phys.eos.rho0;
  q.inv_rho0 = m_scene.phys.eos.inv_rho0;
  float err = 0.0f;
  int it = 0, retries = 0;
  StepStatus st = m_status;
  PcisphStats& S = m_pcisph_stats;
  Domain& d = *m_domain;
  while (true) {
    q.delta = pcisphDelta(m_grad_square_sum, m_scene.fluid_mass, m_dt, c.rest_density);
    it = 0;
    while (true) {
      // A retried step starts its pressure from 0 whatever solver.warm_start says: the pressure
      // of the failed attempt was made for a larger dt.
      q.carry = (it == 0 && (!c.warm_start || retries > 0)) ? 0.0f : 1.0f;
      m_backend->predict(float(m_dt));
      d.refresh(*m_backend, HaloField::kFluidPredicted);
      const float err_before = err;
      err = m_backend->predictedDensity(q);
      m_domain->maxAll(&err, 1);
      if (it > 0 && err > err_before) ++S.rising_iterations;
      d.refresh(*m_backend, HaloField::kFluidRhoP);
      passThenRefresh(&Backend::computeWallPressure, HaloField::kWallRhoP);
      st = globalMotion(m_backend->pressureForces());
      ++it;
      if (it >= c.max_iterations) break;
      if (it >= c.min_iterations && err <= float(c.density_error)) break;
    }
    S.iterations += it;
    if (err <= float(c.density_error) || !adapt || m_dt <= dt_floor) break;
    // Adaptive time step (after Ihmsen et al. 2010): the cap was reached above the target, so
    // the step is taken again with a smaller dt. Nothing was committed: predict() writes the
    // predicted positions only, and the non-pressure accelerations are recomputed at x(t).
    // The compression the solve leaves behind grows about as dt^2.
    const double shrink = std::clamp(0.9 * std::sqrt(double(c.density_error) / double(err)),
                                     kPcisphRetryShrinkMin, kPcisphRetryShrinkMax);
    m_dt = std::max(dt_floor, m_dt * shrink);
    ++retries;
    ++S.retries;
    st = globalMotion(m_backend->computeNonPressureForces());
  }
  S.last_iterations = it;
  S.last_density_error = err;
  S.max_density_error = std::max(S.max_density_error, err);
  S.max_iterations_used = std::max(S.max_iterations_used, it);
  ++S.steps;
  if (S.min_dt == 0 || m_dt < S.min_dt) S.min_dt = m_dt;
  if (!(err <= float(c.density_error))) {
    ++S.cap_hits;
    if (S.cap_hits <= 10 || S.cap_hits % 100 == 0)
      logWarn(fmt::format(
          "PCISPH step {} (t = {:.6g} s, dt = {:.3g} s): solver.max_iterations = {} reached with "
          "a density error of {:.3g}% above solver.density_error = {:.3g}% ({} such step{} so "
          "far); {}",
          m_step + 1, m_time, m_dt, c.max_iterations, 100.0 * err, 100.0 * c.density_error,
          S.cap_hits, S.cap_hits == 1 ? "" : "s",
          adapt ? fmt::format("dt is at its floor, the weakly compressible step "
                              "time.cfl h / (c0 + max |v|) = {:.3g} s",
                              dt_floor)
                : "consider a smaller time.cfl or time.dt_max, or solver.adaptive_dt = true"));
  }
  if (err > std::max(kPcisphDivergedFactor * double(c.density_error), kPcisphDivergedMin)) {
    // The solve lost the density: continuing would silently produce nonsense pressures.
    throw SimulationError(
        fmt::format("numerical trouble at step {} (t = {:.6g} s): the PCISPH pressure solve "
                    "diverged, largest compression {:.3g}% after {} iterations at dt = {:.3g} s "
                    "(solver.density_error = {:.3g}%{}); use solver.method = \"wcsph\", "
                    "solver.warm_start = true or a coarser particles.spacing",
                    m_step + 1, m_time, 100.0 * err, it, m_dt, 100.0 * c.density_error,
                    adapt ? ", dt at its floor" : ", solver.adaptive_dt off"),
        m_step + 1, 0xffffffffu);
  }
  if (adapt) {
    // The limit for the next step: hold it after a retry, let it grow back while the solve is
    // easy (within a quarter of the cap, or solver.min_iterations), ease it off above half the
    // cap.
    double next = m_dt;
    if (retries == 0) {
      if (it <= std::max(c.min_iterations, c.max_iterations / 4)) next = m_dt * kPcisphDtGrowth;
      else if (it * 2 > c.max_iterations) next = m_dt * kPcisphDtEase;
    }
    m_dt_limit = std::min(next, c.dt_max);
  }
  checkDt(c.dt_max, m_status.max_speed > 0 ? c.cfl * double(m_scene.phys.h) / double(m_status.max_speed)
                                           : c.dt_max);
  const StepStatus g = m_backend->integrate(float(m_dt));
  m_status.max_accel = st.max_accel;  // of the final accelerations (for reports)
  finishStep(g);
}

void Simulation::finishStep(const StepStatus& g) {
  m_time += m_dt;
  ++m_step;
  const Domain& d = *m_domain;
  const int first = d.firstFlagged(g.flags != 0);
  if (first >= d.size()) return;
  // The lowest flagged rank holds the lowest flagged particle in the global (key, id) order; its
  // index among the owned particles plus the lower ranks' counts is the one-rank index. Its
  // position and velocity go into the message of a particle that left the domain.
  ParticleStore local;
  m_backend->download(local);
  float words[10] = {};
  uint32_t bits[3] = {g.flags, 0, g.particle_id};
  unsigned long long before = 0, mine = 0, offset = 0;
  for (std::size_t i = 0; i < local.size(); ++i) {
    if (isGhost(local.kind[i])) continue;
    ++mine;
    if (d.rank() == first && i < g.particle_index) ++before;
  }
  if (d.rank() == first && g.particle_index < local.size()) {
    const std::size_t i = g.particle_index;
    const float v[6] = {local.x[i], local.y[i], local.z[i], local.vx[i], local.vy[i], local.vz[i]};
    std::copy(v, v + 6, words);
  }
  words[6] = g.value;
  if (d.distributed()) {
    MPI_CHECK(MPI_Exscan(&mine, &offset, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, d.comm()));
    if (d.rank() == 0) offset = 0;
    bits[1] = uint32_t(offset + before);
    MPI_CHECK(MPI_Bcast(bits, 3, MPI_UINT32_T, first, d.comm()));
    MPI_CHECK(MPI_Bcast(words, 7, MPI_FLOAT, first, d.comm()));
  } else {
    bits[1] = uint32_t(before);
  }
  StepStatus st = g;
  st.flags = bits[0];
  st.particle_index = bits[1];
  st.particle_id = bits[2];
  st.value = words[6];
  m_status.flags = st.flags;
  m_status.particle_index = st.particle_index;
  m_status.particle_id = st.particle_id;
  m_status.value = st.value;
  std::string msg = describeStatus(st, m_step, m_time);
  if ((st.flags & kStatusEscaped) && !(st.flags & kStatusNaN)) {
    const double pos[3] = {words[0], words[1], words[2]}, vel[3] = {words[3], words[4], words[5]};
    msg = fmt::format("numerical trouble at step {} (t = {:.6g} s): {} (particle id {}, sorted "
                      "index {})",
                      m_step, m_time,
                      domainExitMessage(m_scene.cfg, st.particle_id, pos, vel, m_step, m_time),
                      st.particle_id, st.particle_index);
  }
  if (d.distributed()) msg += fmt::format(" [rank {} of {}]", first, d.size());
  throw SimulationError(msg, m_step, st.particle_id);
}

namespace {
ParticleStore ofKind(ParticleStore s, bool ghosts) {
  std::vector<uint32_t> keep;
  keep.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    if (isGhost(s.kind[i]) == ghosts) keep.push_back(uint32_t(i));
  if (keep.size() != s.size()) s.permute(keep);
  return s;
}
}  // namespace

void Simulation::refreshGhostPositions() {
  if (!m_initialised) initialise();
  m_domain->refresh(*m_backend, HaloField::kFluidPosition);
}

ParticleStore Simulation::snapshot() {
  ParticleStore s;
  m_backend->download(s);
  return m_domain->distributed() ? ofKind(std::move(s), false) : s;
}

ParticleStore Simulation::snapshotWithSurface(std::vector<std::uint8_t>& surface) {
  if (!m_initialised) initialise();
  ParticleStore s;
  m_backend->download(s);
  // Indices in the backend's sorted order, that of the download (owned and ghosts).
  surface.assign(s.size(), 0);
  for (const uint32_t i : m_backend->surfaceParticles()) surface[i] = 1;
  if (!m_domain->distributed()) return s;
  std::vector<uint32_t> keep;
  keep.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!isGhost(s.kind[i])) keep.push_back(uint32_t(i));
  if (keep.size() == s.size()) return s;
  std::vector<std::uint8_t> owned(keep.size());
  for (std::size_t k = 0; k < keep.size(); ++k) owned[k] = surface[keep[k]];
  surface.swap(owned);
  s.permute(keep);
  return s;
}

ParticleStore Simulation::ghosts() {
  ParticleStore s;
  m_backend->download(s);
  return ofKind(std::move(s), true);
}

ParticleStore Simulation::gather(int root) {
  ParticleStore mine = snapshot();
  const Domain& d = *m_domain;
  if (!d.distributed()) return mine;
  const int size = d.size();
  int n = int(mine.size());
  std::vector<int> counts(size), displs(size + 1, 0);
  MPI_CHECK(MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, root, d.comm()));
  for (int r = 0; r < size; ++r) displs[r + 1] = displs[r] + counts[r];
  ParticleStore all;
  if (d.rank() == root) all.resize(std::size_t(displs[size]));
  // Field by field (ParticleStore::forEachField, 4-byte words each) straight into the store:
  // the root holds the gathered state once.
  std::vector<const void*> src;
  mine.forEachField([&](const char*, const auto& v) { src.push_back(v.data()); });
  std::size_t f = 0;
  all.forEachField([&](const char*, auto& dst) {
    static_assert(sizeof(dst[0]) == 4, "fields are 4-byte words");
    MPI_CHECK(MPI_Gatherv(src[f++], n, MPI_UINT32_T, dst.data(), counts.data(), displs.data(),
                          MPI_UINT32_T, root, d.comm()));
  });
  return all;
}

std::size_t Simulation::globalCount() {
  return std::size_t(m_domain->sumAll((long long)m_backend->ownedCount()));
}

std::string rankMap(MPI_Comm comm, const std::string& device, std::size_t particles,
                    std::size_t fluid) {
  int rank = 0, size = 1, len = 0;
  MPI_CHECK(MPI_Comm_rank(comm, &rank));
  MPI_CHECK(MPI_Comm_size(comm, &size));
  char host[MPI_MAX_PROCESSOR_NAME] = {0};
  MPI_CHECK(MPI_Get_processor_name(host, &len));
  constexpr int kLine = 256;
  char line[kLine] = {0};
  const std::string s = fmt::format("rank {} -> {} -> {}: {} particles ({} fluid)", rank, host,
                                    device, particles, fluid);
  std::strncpy(line, s.c_str(), kLine - 1);
  std::vector<char> all(rank == 0 ? std::size_t(kLine) * size : 1);
  MPI_CHECK(MPI_Gather(line, kLine, MPI_CHAR, all.data(), kLine, MPI_CHAR, 0, comm));
  std::string out;
  if (rank == 0)
    for (int r = 0; r < size; ++r) out += std::string(&all[std::size_t(r) * kLine]) + "\n";
  return out;
}

int runOrAbort(MPI_Comm comm, const std::function<int()>& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    int rank = 0, size = 1;
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &size);
    std::fprintf(stderr, "error: rank %d of %d: %s\n(aborting all ranks)\n", rank, size, e.what());
    std::fflush(stderr);
    MPI_Abort(comm, 1);
    return 1;
  }
}

}  // namespace sph
