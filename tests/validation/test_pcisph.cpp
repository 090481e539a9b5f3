// PCISPH (Solenthaler & Pajarola 2009) on the CPU backend: the hydrostatic tank meets the
// density-error target in every step within the iteration cap and stays at rest with the
// hydrostatic pressure; a short dam break stays finite and inside; the cap is reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <fmt/format.h>

#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"
#include "../common/dam_break_run.h"
#include "../common/layer_averages.h"

using namespace sph;

namespace {

std::string sourcePath(const char* rel) { return std::string(SPH_SOURCE_DIR) + "/" + rel; }

}  // namespace

TEST(Pcisph, HydrostaticTankMeetsDensityTargetAndStaysAtRest) {
  SceneConfig cfg = loadScene(sourcePath("configs/validation/hydrostatic_tank.toml"),
                              {"output.interval=0", "solver.method=\"pcisph\"", "time.end=0.3"});
  const double eta = cfg.density_error;
  const int cap = cfg.max_iterations;
  Scene scene = buildScene(cfg);
  const double H = cfg.fluids[0].box.max[2] - cfg.fluids[0].box.min[2];
  const double z0 = cfg.fluids[0].box.min[2];
  const double dx = cfg.spacing, rho0 = cfg.rest_density, g = -cfg.gravity[2];
  const auto box = cfg.container;
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  ASSERT_TRUE(sim.pcisph());
  sim.initialise();

  test_support::LayerAverages avg{z0, dx, {}, {}};
  int samples = 0;
  while (sim.time() < cfg.end_time) {
    sim.step();
    const PcisphStats& st = sim.pcisphStats();
    ASSERT_LE(st.last_density_error, eta) << "step " << sim.stepCount();
    ASSERT_LE(st.last_iterations, cap) << "step " << sim.stepCount();
    ASSERT_GE(st.last_iterations, cfg.min_iterations) << "step " << sim.stepCount();
    if (sim.time() < 0.5 * cfg.end_time || sim.stepCount() % 10 != 0) continue;
    ++samples;
    avg.add(sim.snapshot());
  }
  ASSERT_GT(samples, 3);
  EXPECT_EQ(sim.pcisphStats().cap_hits, 0);
  EXPECT_GT(sim.pcisphStats().steps, 100);

  // At rest: speeds small against the free-fall speed over H, sqrt(2 g H) = 2 m/s (measured:
  // mean speed under 1%, the fastest particle under 5% of it); a wrong pressure correction
  // makes the column collapse or jump (tens of %).
  const ParticleStore s = sim.snapshot();
  float vmax = 0;
  double vsum = 0;
  long nf = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kFluid) continue;
    const float v = std::sqrt(s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.vz[i] * s.vz[i]);
    vmax = std::max(vmax, v);
    vsum += v;
    ++nf;
    ASSERT_GT(s.x[i], box.min[0]);
    ASSERT_LT(s.x[i], box.max[0]);
    ASSERT_GT(s.y[i], box.min[1]);
    ASSERT_LT(s.y[i], box.max[1]);
    ASSERT_GT(s.z[i], box.min[2]);
    ASSERT_LT(s.z[i], z0 + H + 2 * dx) << "water at rest must not rise";
  }
  const double v_ref = std::sqrt(2 * g * H);
  std::printf("hydrostatic PCISPH: %lld steps, %.2f iterations per step, largest density error "
              "%.3g%%, mean speed %.3g m/s, max speed %.3g m/s\n",
              (long long)sim.pcisphStats().steps, sim.pcisphStats().meanIterations(),
              100.0 * sim.pcisphStats().max_density_error, vsum / double(nf), vmax);
  EXPECT_LT(vsum / double(nf), 0.02 * v_ref) << "the tank must stay at rest";
  EXPECT_LT(vmax, 0.1 * v_ref) << "the tank must stay at rest";

  // The pressure the iterations converge to is hydrostatic below the surface layer: its
  // time-averaged layer values against depth have the slope rho0 g (least squares) within 10%,
  // and the mean over those layers is the mean of rho0 g depth within 10%. (Starting every
  // step from p = 0, three iterations leave layer-to-layer noise of tens of percent, so single
  // layers are not held to the 5% of the WCSPH test.)
  const long n_layers = std::lround(H / dx);
  const double surface_layer = 4.0 * cfg.h_factor * dx;
  double sd = 0, sp = 0, sdd = 0, sdp = 0, sref = 0;
  int checked = 0;
  for (const auto& [layer, acc] : avg.pressure) {
    if (layer < 0 || layer >= n_layers) continue;
    const double z = avg.meanZ(layer);
    const double depth = H - (z - z0);
    if (depth < surface_layer) continue;
    const double p = acc.first / double(acc.second);
    sd += depth, sp += p, sdd += depth * depth, sdp += depth * p, sref += rho0 * g * depth;
    ++checked;
  }
  ASSERT_GE(checked, int(n_layers) - int(std::ceil(surface_layer / dx)) - 1);
  const double slope = (checked * sdp - sd * sp) / (checked * sdd - sd * sd);
  std::printf("hydrostatic PCISPH: dp/d(depth) = %.4g Pa/m (rho0 g = %.4g), mean layer pressure "
              "%.4g Pa (hydrostatic %.4g)\n",
              slope, rho0 * g, sp / checked, sref / checked);
  EXPECT_NEAR(slope, rho0 * g, 0.1 * rho0 * g);
  EXPECT_NEAR(sp / checked, sref / checked, 0.1 * sref / checked);
}

TEST(Pcisph, IterationCapIsCountedWhenTheTargetIsOutOfReach) {
  SceneConfig cfg = loadScene(sourcePath("configs/validation/hydrostatic_tank.toml"),
                              {"output.interval=0", "solver.method=\"pcisph\"",
                               "solver.density_error=1e-7", "solver.min_iterations=1",
                               "solver.max_iterations=2", "solver.adaptive_dt=false"});
  Simulation sim(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  for (int i = 0; i < 20; ++i) sim.step();
  const PcisphStats& st = sim.pcisphStats();
  EXPECT_EQ(st.steps, 20);
  EXPECT_EQ(st.iterations, 40);
  EXPECT_EQ(st.max_iterations_used, 2);
  EXPECT_EQ(st.cap_hits, 20) << "every step ends above a target of 1e-7";
  EXPECT_GT(st.max_density_error, 1e-7f);
}

// Fine resolution (issue 18): a column 10 particles wide, H/dx = 40. With the unrelaxed eq. 8
// delta (omega = 1) the largest compression alternated between two particles from one iteration
// to the next (the error rose in about every other iteration after the first 25 steps), solves
// ran long, and the column blew up within 1 s (kicks with 3-7 times the hydrostatic wall
// pressure). Relaxed (kPcisphRelaxation) every solve converges monotonically.
TEST(Pcisph, FineColumnSolveConvergesMonotonically) {
  SceneConfig cfg = loadScene(sourcePath("configs/validation/hydrostatic_tank.toml"),
                              {"output.interval=0", "solver.method=\"pcisph\"",
                               "particles.spacing=0.005"});
  cfg.fluids[0].box.max[0] = cfg.fluids[0].box.max[1] = 0.05;
  cfg.container.max[0] = cfg.container.max[1] = 0.05;
  cfg.container.max[2] = 0.21;
  const double H = cfg.fluids[0].box.max[2] - cfg.fluids[0].box.min[2];
  Simulation sim(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  float pmax_wall = 0;
  for (int i = 0; i < 40; ++i) {
    sim.step();
    ASSERT_LE(sim.pcisphStats().last_density_error, cfg.density_error) << "step " << i + 1;
  }
  const ParticleStore s = sim.snapshot();
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.kind[i] != kFluid) pmax_wall = std::max(pmax_wall, s.p[i]);
  const PcisphStats& st = sim.pcisphStats();
  const double p_floor = cfg.rest_density * -cfg.gravity[2] * H;
  std::printf("fine column PCISPH: %lld steps, %lld iterations, %lld with a rising error, most "
              "%d in one solve, wall pressure %.4g Pa (rho0 g H = %.4g)\n",
              st.steps, st.iterations, st.rising_iterations, st.max_iterations_used,
              double(pmax_wall), p_floor);
  EXPECT_EQ(st.rising_iterations, 0) << "the pressure iteration oscillates";
  EXPECT_LT(pmax_wall, 1.5 * p_floor);
}

TEST(Pcisph, DamBreakStaysFiniteAndInside) {
  test_support::DamBreakRun r;
  ASSERT_NO_FATAL_FAILURE(test_support::runDamBreakChecked({"solver.method=\"pcisph\""}, 100, r));
  Simulation& sim = *r.sim;
  const SceneConfig& cfg = r.cfg;
  const double front = r.front, front0 = r.front0;
  const PcisphStats& st = sim.pcisphStats();
  EXPECT_GT(sim.time(), 0.09);
  EXPECT_GT(front, front0 + 0.05) << "the column must collapse and the front advance";
  EXPECT_LE(st.max_iterations_used, cfg.max_iterations);
  EXPECT_EQ(st.cap_hits, 0) << "largest density error " << st.max_density_error;
  ::testing::Test::RecordProperty("pcisph_mean_iterations", std::to_string(st.meanIterations()));
  std::printf("dam break PCISPH: %lld steps to t = %.3f s, %.2f iterations per step (most %d), "
              "largest density error %.3g%%\n",
              (long long)st.steps, sim.time(), st.meanIterations(), st.max_iterations_used,
              100.0 * st.max_density_error);
}

namespace {

// The hydrostatic tank with a time step too large for its spacing: time.dt_max = 4 ms
// (the CFL bound does not apply to a fluid at rest) and a cap of 10 iterations.
SceneConfig largeStepTank(bool adaptive) {
  return loadScene(sourcePath("configs/validation/hydrostatic_tank.toml"),
                   {"output.interval=0", "solver.method=\"pcisph\"", "time.dt_max=0.004",
                    "solver.max_iterations=10",
                    std::string("solver.adaptive_dt=") + (adaptive ? "true" : "false")});
}

}  // namespace

TEST(Pcisph, FixedLargeStepMissesTheTarget) {
  // The premise of the adaptive test below: at dt = 4 ms the solve cannot hold 1% within 10
  // iterations, so steps end above the target.
  Simulation sim(buildScene(largeStepTank(false)), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  while (sim.time() < 0.2) sim.step();
  const PcisphStats& st = sim.pcisphStats();
  std::printf("fixed dt 4 ms: %lld steps, %lld above the target, largest error %.3g%%\n",
              st.steps, st.cap_hits, 100.0 * st.max_density_error);
  EXPECT_GT(st.cap_hits, 0);
  EXPECT_EQ(st.retries, 0);
  EXPECT_DOUBLE_EQ(st.min_dt, 0.004);
}

TEST(Pcisph, AdaptiveStepRetriesAndMeetsTheTargetEveryStep) {
  const SceneConfig cfg = largeStepTank(true);
  Simulation sim(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  double dt_sum = 0;
  while (sim.time() < 0.2) {
    sim.step();
    const PcisphStats& st = sim.pcisphStats();
    ASSERT_LE(st.last_density_error, cfg.density_error) << "step " << sim.stepCount();
    ASSERT_LE(sim.lastDt(), cfg.dt_max);
    ASSERT_GT(sim.dtLimit(), 0.0);
    ASSERT_LE(sim.dtLimit(), cfg.dt_max);
    dt_sum += sim.lastDt();
  }
  const PcisphStats& st = sim.pcisphStats();
  std::printf("adaptive: %lld steps, %lld retried, dt %.3g..%.3g s (mean %.3g), %.2f iterations "
              "per step\n",
              st.steps, st.retries, st.min_dt, cfg.dt_max, dt_sum / double(st.steps),
              st.meanIterations());
  EXPECT_EQ(st.cap_hits, 0);
  EXPECT_GT(st.retries, 0) << "the first step at 4 ms must have been retried";
  EXPECT_LT(st.min_dt, 0.8 * cfg.dt_max);
  // Retries stay rare once the limit has settled: the growth is 2% per easy step.
  EXPECT_LT(double(st.retries), 0.2 * double(st.steps));
  // The fluid stays at rest (a diverging solve would not).
  const ParticleStore s = sim.snapshot();
  double vmax = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.kind[i] == kFluid)
      vmax = std::max(vmax, std::sqrt(double(s.vx[i]) * s.vx[i] + double(s.vy[i]) * s.vy[i] +
                                      double(s.vz[i]) * s.vz[i]));
  std::printf("largest fluid speed at t = %.3f s: %.3g m/s\n", sim.time(), vmax);
  EXPECT_LT(vmax, 0.1);
}

TEST(Pcisph, RestoredDtLimitContinuesBitwise) {
  // The adaptive limit is restart state: a run restored at step k with dt and dt_limit continues
  // exactly like the uninterrupted run.
  const SceneConfig cfg = largeStepTank(true);
  Simulation a(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  a.initialise();
  for (int i = 0; i < 15; ++i) a.step();
  ASSERT_GT(a.pcisphStats().retries, 0);
  Simulation b(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  b.restore(a.snapshot(), a.time(), a.stepCount(), a.lastDt(), a.dtLimit());
  b.initialise();
  Simulation c(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  c.restore(a.snapshot(), a.time(), a.stepCount(), a.lastDt(), 0.0);  // limit lost
  c.initialise();
  for (int i = 0; i < 10; ++i) a.step(), b.step(), c.step();
  EXPECT_EQ(a.lastDt(), b.lastDt());
  EXPECT_EQ(a.time(), b.time());
  const ParticleStore sa = a.snapshot(), sb = b.snapshot();
  ASSERT_EQ(sa.size(), sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    ASSERT_EQ(sa.id[i], sb.id[i]);
    ASSERT_EQ(sa.z[i], sb.z[i]) << "particle " << sa.id[i];
    ASSERT_EQ(sa.p[i], sb.p[i]) << "particle " << sa.id[i];
  }
  EXPECT_NE(a.time(), c.time()) << "without the limit the restored run takes other steps";
}

TEST(Pcisph, DivergedSolveStopsTheRunNamingTheStep) {
  // Two iterations at ~7 ms with the adaptive step off: the compression passes 10x the 1%
  // target within a few steps, and the run must stop there instead of going on.
  const SceneConfig cfg = loadScene(
      sourcePath("configs/validation/hydrostatic_tank.toml"),
      {"output.interval=0", "solver.method=\"pcisph\"", "time.dt_max=0.008",
       "solver.max_iterations=2", "solver.min_iterations=1", "solver.adaptive_dt=false"});
  Simulation sim(buildScene(cfg), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  std::string what;
  long long at = -1;
  try {
    for (int i = 0; i < 40; ++i) sim.step();
  } catch (const SimulationError& e) {
    what = e.what();
    at = e.step();
  }
  ASSERT_FALSE(what.empty()) << "40 steps went on with a diverged solve";
  EXPECT_NE(what.find("PCISPH pressure solve diverged"), std::string::npos) << what;
  EXPECT_NE(what.find(fmt::format("at step {} ", at)), std::string::npos) << what;
  EXPECT_EQ(sim.stepCount(), at - 1) << "the failing step is not committed";
  EXPECT_GT(sim.pcisphStats().last_density_error, 0.1f);
  // The adaptive step keeps the same scene well away from divergence (with only 2 iterations it
  // still ends a few steps above 1%, with dt at the acoustic floor).
  SceneConfig ok = cfg;
  ok.adaptive_dt = true;
  Simulation sim2(buildScene(ok), makeCpuBackend(BackendOptions{}));
  sim2.initialise();
  for (int i = 0; i < 40; ++i) ASSERT_NO_THROW(sim2.step()) << "step " << i + 1;
  std::printf("adaptive, 2 iterations: largest error %.3g%%, %lld steps above 1%%, %lld retried\n",
              100.0 * sim2.pcisphStats().max_density_error, sim2.pcisphStats().cap_hits,
              sim2.pcisphStats().retries);
  EXPECT_LT(sim2.pcisphStats().max_density_error, 0.03f);
}
