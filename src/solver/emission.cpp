#include "solver/emission.h"

#include <fmt/format.h>

#include "solver/solver.h"

namespace sph {

EmitterState initialEmitterState(const Scene& scene) {
  EmitterState st;
  st.layers.assign(scene.cfg.emitters.size(), 0);
  st.next_id = scene.particles.size();
  return st;
}

void emitLayers(const Scene& scene, const MortonTables& tables, double t, long long step,
                EmitterState& state, Domain::Arrivals& out) {
  const SceneConfig& cfg = scene.cfg;
  // The largest id a particle may take: 0xFFFFFFFF means "no particle" in guard messages.
  constexpr std::uint64_t kMaxId = 0xFFFFFFFEull;
  for (std::size_t e = 0; e < cfg.emitters.size(); ++e) {
    const Emitter& em = cfg.emitters[e];
    const NozzleLattice& L = scene.nozzles[e];
    long long& k = state.layers[e];
    while (layerBeforeStop(em, L, k) && layerTime(em, L, k) <= t) {
      const double travelled = L.speed * (t - layerTime(em, L, k));
      if (state.next_id + L.perLayer() - 1 > kMaxId)
        throw SimulationError(
            fmt::format("emitter[{}]: layer {} at step {} (t = {:.6g} s) would take particle ids "
                        "beyond 2^32 - 2 ({} particles emitted so far); particle ids are 32-bit: "
                        "shorten the run, lower the flow rate or coarsen particles.spacing",
                        e, k, step, t, state.emitted),
            step, 0xffffffffu);
      for (std::size_t j = 0; j < L.perLayer(); ++j) {
        const Vec3d p = L.point(em, j);
        ParticleRecord r{};
        r.x = float(p[0] + travelled * L.d[0]);
        r.y = float(p[1] + travelled * L.d[1]);
        r.z = float(p[2] + travelled * L.d[2]);
        r.mass = float(scene.fluid_mass);
        r.vx = float(L.speed * L.d[0]);
        r.vy = float(L.speed * L.d[1]);
        r.vz = float(L.speed * L.d[2]);
        r.kind = kFluid;
        r.rho = float(cfg.rest_density);
        r.p = 0.0f;
        r.id = std::uint32_t(state.next_id++);
        r.aux = 0;
        out.records.push_back(r);
        out.keys.push_back(
            sortKey(particleKey(tables, scene.phys.grid, Vec3{r.x, r.y, r.z}), r.id));
      }
      state.emitted += L.perLayer();
      ++k;
    }
  }
}

}  // namespace sph
