#include "solver/solver.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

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

Simulation::Simulation(Scene scene, std::unique_ptr<Backend> backend, int)
    : m_scene(std::move(scene)), m_backend(std::move(backend)) {}

void Simulation::restore(ParticleStore particles, double time, long long step, double last_dt) {
  if (m_initialised) throw std::logic_error("Simulation::restore: call it before initialise()");
  m_scene.particles = std::move(particles);
  m_time = time;
  m_step = step;
  m_dt = last_dt;
  m_restored = true;
}

void Simulation::initialise() {
  if (!m_restored)
    computeBoundaryMasses(m_scene.particles, m_scene.phys, m_scene.cfg.rest_density);
  m_backend->setParams(m_scene.phys, m_scene.surf);
  m_backend->upload(m_scene.particles);
  m_backend->buildNeighbours();
  m_backend->computeDensity();
  m_status = m_backend->computeForces();
  m_initialised = true;
  m_forces_ready = true;
}

void Simulation::step() {
  if (!m_initialised) initialise();
  if (!m_forces_ready) {
    m_backend->buildNeighbours();
    m_backend->computeDensity();
    m_status = m_backend->computeForces();
  }
  m_forces_ready = false;
  m_dt = cflTimeStep(m_scene.phys, m_scene.cfg.cfl, m_scene.cfg.dt_max, m_status.max_speed,
                     m_status.max_accel);
  const StepStatus g = m_backend->integrate(float(m_dt));
  m_time += m_dt;
  ++m_step;
  if (g.flags != 0) {
    m_status.flags = g.flags;
    m_status.particle_index = g.particle_index;
    m_status.particle_id = g.particle_id;
    m_status.value = g.value;
    throw SimulationError(describeStatus(g, m_step, m_time), m_step, g.particle_id);
  }
}

ParticleStore Simulation::snapshot() {
  ParticleStore s;
  m_backend->download(s);
  return s;
}

}  // namespace sph
