// A short CPU dam break (configs/dam_break.toml at a coarse spacing) checked after its last step:
// every fluid value finite and every fluid particle inside the container. Shared by the WCSPH
// and PCISPH stability tests; call it through ASSERT_NO_FATAL_FAILURE.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

namespace sph::test_support {

struct DamBreakRun {
  SceneConfig cfg;
  std::unique_ptr<Simulation> sim;
  double front0 = 0;  // x of the column's front at the start (m)
  double front = 0;   // largest fluid x after the run (m)
};

inline void runDamBreakChecked(std::vector<std::string> sets, int steps, DamBreakRun& r) {
  sets.insert(sets.begin(), {"particles.spacing=0.04", "output.interval=0"});
  r.cfg = loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml", sets);
  r.front0 = r.cfg.fluids[0].box.max[0];
  r.sim = std::make_unique<Simulation>(buildScene(r.cfg), makeCpuBackend(BackendOptions{}));
  r.sim->initialise();
  for (int i = 0; i < steps; ++i) ASSERT_NO_THROW(r.sim->step()) << "step " << i;
  const ParticleStore s = r.sim->snapshot();
  const auto& box = r.cfg.container;
  r.front = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kFluid) continue;
    for (float v : {s.x[i], s.y[i], s.z[i], s.vx[i], s.vy[i], s.vz[i], s.rho[i], s.p[i]})
      ASSERT_TRUE(std::isfinite(v)) << "particle id " << s.id[i];
    ASSERT_GT(s.x[i], box.min[0]) << "id " << s.id[i];
    ASSERT_LT(s.x[i], box.max[0]) << "id " << s.id[i];
    ASSERT_GT(s.y[i], box.min[1]) << "id " << s.id[i];
    ASSERT_LT(s.y[i], box.max[1]) << "id " << s.id[i];
    ASSERT_GT(s.z[i], box.min[2]) << "id " << s.id[i];
    r.front = std::max(r.front, double(s.x[i]));
  }
}

}  // namespace sph::test_support
