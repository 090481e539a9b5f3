#include "solver/distributed.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "backend/cpu/cpu_neighbours.h"
#include "core/log.h"
#include "core/mpi_check.h"

namespace sph {

namespace {
// A private communicator (no tag clashes with the caller) whose errors come back to MPI_CHECK,
// which throws with the rank in the message.
MPI_Comm dupWithReturnedErrors(MPI_Comm comm) {
  MPI_Comm c = MPI_COMM_NULL;
  MPI_CHECK(MPI_Comm_dup(comm, &c));
  MPI_CHECK(MPI_Comm_set_errhandler(c, MPI_ERRORS_RETURN));
  return c;
}
}  // namespace

DistributedSimulation::~DistributedSimulation() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized && m_comm != MPI_COMM_NULL) MPI_Comm_free(&m_comm);
}

DistributedSimulation::DistributedSimulation(MPI_Comm comm, Scene scene,
                                             std::unique_ptr<Backend> backend)
    : m_comm(dupWithReturnedErrors(comm)),
      m_scene(std::move(scene)),
      m_backend(std::move(backend)),
      m_decomp(m_comm, &m_comm_stats) {
  MPI_CHECK(MPI_Comm_rank(m_comm, &m_rank));
  MPI_CHECK(MPI_Comm_size(m_comm, &m_size));
  if (!m_backend->supportsGhosts())
    throw std::runtime_error(fmt::format(
        "rank {}: the {} backend has no ghost-particle support; distributed runs need the cpu "
        "backend (--backend cpu)",
        m_rank, m_backend->name()));
  fillMortonTables(m_tables);
}

void DistributedSimulation::restore(ParticleStore particles, double time, long long step,
                                    double last_dt) {
  if (m_initialised)
    throw std::logic_error("DistributedSimulation::restore: call it before initialise()");
  m_scene.particles = std::move(particles);
  m_time = time;
  m_step = step;
  m_dt = last_dt;
  m_restored = true;
}

void DistributedSimulation::initialise() {
  // Every rank holds the same whole scene; boundary masses come out identical everywhere.
  if (!m_restored)
    computeBoundaryMasses(m_scene.particles, m_scene.phys, m_scene.cfg.rest_density);
  const ParticleStore& all = m_scene.particles;
  const std::size_t n = all.size();
  const std::size_t b = n * std::size_t(m_rank) / std::size_t(m_size);
  const std::size_t e = n * std::size_t(m_rank + 1) / std::size_t(m_size);
  std::vector<uint32_t> mine(e - b);
  for (std::size_t i = b; i < e; ++i) mine[i - b] = uint32_t(i);
  m_owned = all;
  m_owned.permute(mine);
  m_scene.particles = ParticleStore{};  // the rank's share lives in m_owned from now on
  // Initial balance by key, then the first passes (whose migration moves everyone home).
  std::vector<uint32_t> keys;
  computeKeys(m_tables, m_scene.phys.grid, m_owned, keys);
  std::vector<SortKey> sk(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) sk[i] = sortKey(keys[i], m_owned.id[i]);
  m_decomp.balance(sk);
  m_backend->setParams(m_scene.phys, m_scene.surf);
  prepare();
  downloadOwned();  // owned() carries the first densities and pressures (the step-0 output)
  m_initialised = true;
  m_forces_ready = true;
}

void DistributedSimulation::migrate(std::vector<uint32_t>& keys) {
  m_migration.plan(m_decomp, m_owned, keys, &m_comm_stats);
  m_migration.apply(m_owned, keys);
  m_migrated += m_migration.numExport();
}

void DistributedSimulation::prepare() {
  const double t_begin = commClock();
  // 1-3: keys, migration (and rebalance), sort of the owned particles.
  std::vector<uint32_t> keys;
  computeKeys(m_tables, m_scene.phys.grid, m_owned, keys);
  migrate(keys);
  const double imb = m_decomp.imbalance(m_owned.size());
  if (imb > m_scene.cfg.rebalance_threshold) {
    std::vector<SortKey> sk(keys.size());
    for (std::size_t i = 0; i < keys.size(); ++i) sk[i] = sortKey(keys[i], m_owned.id[i]);
    m_decomp.balance(sk);
    migrate(keys);
    const double after = m_decomp.imbalance(m_owned.size());
    logInfo(fmt::format("step {}: load imbalance {:.1f}% > {:.1f}%: rebalanced the key ranges "
                        "over {} ranks (now {:.2f}%)",
                        m_step, 100.0 * imb, 100.0 * m_scene.cfg.rebalance_threshold, m_size,
                        100.0 * after));
  }
  {
    const auto order = sortOrder(keys, m_owned.id);
    m_owned.permute(order);
    std::vector<uint32_t> k(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) k[i] = keys[order[i]];
    keys.swap(k);
  }
  // 4: halo.
  std::vector<uint32_t> gkeys;
  m_halo.build(m_decomp, keys, m_scene.phys.grid.block_shift, &m_halo_stats);
  m_halo.importGhosts(m_owned, keys, m_ghosts, gkeys);
  for (auto& k : m_ghosts.kind) k |= kGhostFlag;
  // 5: merge in (key, id) order; inv maps owned i -> i's merged index, ghost k -> n_owned + k's.
  const std::size_t no = m_owned.size(), ng = m_ghosts.size();
  ParticleStore local = m_owned;
  appendParticles(local, m_ghosts);
  keys.insert(keys.end(), gkeys.begin(), gkeys.end());
  const auto order = sortOrder(keys, local.id);
  local.permute(order);
  std::vector<uint32_t> inv(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) inv[order[i]] = uint32_t(i);
  const CommPlan& hp = m_halo.plan();
  std::vector<char> ex_fluid(hp.numExport()), ex_wall(hp.numExport());
  std::vector<char> im_fluid(ng), im_wall(ng);
  m_fluid_export.clear(), m_wall_export.clear(), m_fluid_import.clear(), m_wall_import.clear();
  for (std::size_t e = 0; e < hp.numExport(); ++e) {
    const uint32_t i = hp.exportIndex()[e];
    ex_fluid[e] = baseKind(m_owned.kind[i]) == kFluid;
    ex_wall[e] = !ex_fluid[e];
    (ex_fluid[e] ? m_fluid_export : m_wall_export).push_back(inv[i]);
  }
  for (std::size_t k = 0; k < ng; ++k) {
    im_fluid[k] = baseKind(m_ghosts.kind[k]) == kFluid;
    im_wall[k] = !im_fluid[k];
    (im_fluid[k] ? m_fluid_import : m_wall_import).push_back(inv[no + k]);
  }
  m_fluid_plan = hp.filtered(ex_fluid, im_fluid);
  m_wall_plan = hp.filtered(ex_wall, im_wall);
  double t = commClock();
  m_backend->upload(local);
  m_phase.transfer += commClock() - t;
  t = commClock();
  m_backend->buildNeighbours();  // already in (key, id) order: the permutation is the identity
  // 6-7: density passes with ghost refreshes between them, forces, global maxima.
  m_backend->computeFluidDensity();
  m_phase.device += commClock() - t;
  refresh(m_fluid_plan, m_fluid_export, m_fluid_import);
  t = commClock();
  m_backend->computeWallPressure();
  m_phase.device += commClock() - t;
  refresh(m_wall_plan, m_wall_export, m_wall_import);
  t = commClock();
  m_status = m_backend->computeForces();
  m_phase.device += commClock() - t;
  const double t0 = commClock();
  float local_max[2] = {m_status.max_speed, m_status.max_accel}, global_max[2] = {0, 0};
  MPI_CHECK(MPI_Allreduce(local_max, global_max, 2, MPI_FLOAT, MPI_MAX, m_comm));
  m_status.max_speed = global_max[0];
  m_status.max_accel = global_max[1];
  m_comm_stats.seconds += commClock() - t0;
  m_phase.total += commClock() - t_begin;
}

void DistributedSimulation::refresh(const CommPlan& plan, const std::vector<uint32_t>& export_local,
                                    const std::vector<uint32_t>& import_local) {
  std::vector<float> rho, p;
  double t = commClock();
  m_backend->readField(ScalarField::kDensity, export_local, rho);
  m_backend->readField(ScalarField::kPressure, export_local, p);
  m_phase.transfer += commClock() - t;
  std::vector<uint32_t> send(2 * rho.size()), recv;
  for (std::size_t e = 0; e < rho.size(); ++e) {
    std::memcpy(&send[2 * e], &rho[e], 4);
    std::memcpy(&send[2 * e + 1], &p[e], 4);
  }
  plan.exchangePacked(send, 2, recv);
  rho.resize(plan.numImport());
  p.resize(plan.numImport());
  for (std::size_t k = 0; k < plan.numImport(); ++k) {
    std::memcpy(&rho[k], &recv[2 * k], 4);
    std::memcpy(&p[k], &recv[2 * k + 1], 4);
  }
  t = commClock();
  m_backend->writeField(ScalarField::kDensity, import_local, rho);
  m_backend->writeField(ScalarField::kPressure, import_local, p);
  m_phase.transfer += commClock() - t;
}

void DistributedSimulation::downloadOwned() {
  ParticleStore local;
  const double t = commClock();
  m_backend->download(local);
  m_phase.transfer += commClock() - t;
  std::vector<uint32_t> keep;
  keep.reserve(local.size());
  for (std::size_t i = 0; i < local.size(); ++i)
    if (!isGhost(local.kind[i])) keep.push_back(uint32_t(i));
  local.permute(keep);
  m_owned = std::move(local);
}

void DistributedSimulation::prepareStep() {
  if (!m_initialised) initialise();
  if (!m_forces_ready) prepare();
  m_forces_ready = true;
}

void DistributedSimulation::step() {
  if (!m_initialised) initialise();
  if (!m_forces_ready) prepare();
  m_forces_ready = false;
  const double t_begin = commClock();
  m_dt = cflTimeStep(m_scene.phys, m_scene.cfg.cfl, m_scene.cfg.dt_max, m_status.max_speed,
                     m_status.max_accel);
  const double t_int = commClock();
  const StepStatus g = m_backend->integrate(float(m_dt));
  m_phase.device += commClock() - t_int;
  m_time += m_dt;
  ++m_step;
  // Guards: the lowest flagged rank holds the lowest flagged particle in the global order.
  const double t0 = commClock();
  int flagged = g.flags != 0 ? m_rank : m_size, first = m_size;
  MPI_CHECK(MPI_Allreduce(&flagged, &first, 1, MPI_INT, MPI_MIN, m_comm));
  m_comm_stats.seconds += commClock() - t0;
  if (first < m_size) {
    // Turn the local sorted index into the global one: owned particles before it, plus the
    // owned counts of the lower ranks.
    ParticleStore local;
    m_backend->download(local);
    unsigned long long before = 0, offset = 0;
    if (m_rank == first)
      for (uint32_t i = 0; i < g.particle_index; ++i) before += isGhost(local.kind[i]) ? 0 : 1;
    unsigned long long mine = 0;
    for (auto k : local.kind) mine += isGhost(k) ? 0 : 1;
    MPI_CHECK(MPI_Exscan(&mine, &offset, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, m_comm));
    if (m_rank == 0) offset = 0;
    uint32_t words[4] = {g.flags, uint32_t(offset + before), g.particle_id, 0};
    std::memcpy(&words[3], &g.value, 4);
    MPI_CHECK(MPI_Bcast(words, 4, MPI_UINT32_T, first, m_comm));
    StepStatus st = g;
    st.flags = words[0];
    st.particle_index = words[1];
    st.particle_id = words[2];
    std::memcpy(&st.value, &words[3], 4);
    m_status.flags = st.flags;
    m_status.particle_index = st.particle_index;
    m_status.particle_id = st.particle_id;
    m_status.value = st.value;
    m_owned = std::move(local);
    std::vector<uint32_t> keep;
    for (std::size_t i = 0; i < m_owned.size(); ++i)
      if (!isGhost(m_owned.kind[i])) keep.push_back(uint32_t(i));
    m_owned.permute(keep);
    throw SimulationError(
        fmt::format("{} [rank {} of {}]", describeStatus(st, m_step, m_time), first, m_size),
        m_step, st.particle_id);
  }
  downloadOwned();
  m_phase.total += commClock() - t_begin;
}

ParticleStore DistributedSimulation::gather(int root) const {
  int n = int(m_owned.size());
  std::vector<int> counts(m_size), displs(m_size + 1, 0);
  MPI_CHECK(MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, root, m_comm));
  for (int r = 0; r < m_size; ++r) displs[r + 1] = displs[r] + counts[r];
  ParticleStore all;
  if (m_rank == root) all.resize(std::size_t(displs[m_size]));
  auto one = [&](const auto& src, auto& dst) {
    MPI_CHECK(MPI_Gatherv(src.data(), n, MPI_UINT32_T, dst.data(), counts.data(), displs.data(),
                          MPI_UINT32_T, root, m_comm));
  };
  one(m_owned.x, all.x), one(m_owned.y, all.y), one(m_owned.z, all.z);
  one(m_owned.vx, all.vx), one(m_owned.vy, all.vy), one(m_owned.vz, all.vz);
  one(m_owned.rho, all.rho), one(m_owned.p, all.p), one(m_owned.mass, all.mass);
  one(m_owned.id, all.id), one(m_owned.kind, all.kind);
  return all;
}

std::size_t DistributedSimulation::globalCount() const {
  unsigned long long n = m_owned.size(), sum = 0;
  MPI_CHECK(MPI_Allreduce(&n, &sum, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, m_comm));
  return std::size_t(sum);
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
