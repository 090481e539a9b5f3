// The error measures of `sph validate` on synthetic series with known answers: the surge-front
// release-delay diagnostic recovers a delay built into the run, the wall-pressure check
// compares the moving average, so a single-sample spike moves the raw peak but not the judged
// one, and the basin level is exact for a run on the model, 3% for one 3% high, subtracts the
// removed particles and compares only the samples of its two windows.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/validate_checks.h"
#include "core/emitters.h"
#include "core/scene_config.h"

using namespace sph;
using namespace sph::app;

namespace {

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

double metric(const CheckResult& r, const std::string& name) {
  for (const auto& m : r.metrics)
    if (m.name == name) return m.value;
  ADD_FAILURE() << "no metric " << name;
  return kNaN;
}

// The measured front of the test: Z(T) = 1 + 0.4 T^2.
double frontZ(double T) { return T <= 0 ? 1.0 : 1.0 + 0.4 * T * T; }

}  // namespace

TEST(ValidateChecks, SurgeFrontDelayDiagnosticRecoversTheDelay) {
  SceneConfig sc;
  sc.fluids.push_back(FluidBlock{BoxRegion{{0, 0, 0}, {0.2, 0.1, 0.4}}, {0, 0, 0}});
  const double a = 0.2, scale = std::sqrt(2 * 9.81 / a);
  CheckSpec spec;
  spec.check = "surge_front";
  spec.t_max = 3.0;
  CsvTable ref;
  ref.header = {"series", "T", "Z"};
  for (double T = 0.5; T <= 3.0 + 1e-9; T += 0.5) ref.rows.push_back({"x", num(T), num(frontZ(T))});
  // The run leads the data by dT = 0.25: its front at T is the data's at T + 0.25.
  CsvTable probes;
  probes.header = {"step", "t [s]", "solver_wall [s]", "front [m]"};
  for (int k = 0; k <= 400; ++k) {
    const double T = 0.01 * k, t = T / scale;
    probes.rows.push_back({num(k), num(t), num(0.001 * k), num(a * frontZ(T + 0.25))});
  }
  const CheckResult r = runCheck(spec, sc, probes, ref);
  EXPECT_GT(metric(r, "front_rms"), 10.0) << "the lead itself is a large error";
  EXPECT_NEAR(metric(r, "front_delay"), 0.25, 0.011);
  EXPECT_LT(metric(r, "front_rms_delayed"), 0.5);
  EXPECT_EQ(metric(r, "front_points"), 6);
}

TEST(ValidateChecks, WallPressurePeakIsJudgedOnTheMovingAverage) {
  SceneConfig sc;
  sc.fluids.push_back(FluidBlock{BoxRegion{{0, 0, 0}, {0.6, 0.05, 0.3}}, {0, 0, 0}});
  PointProbe s;
  s.name = "sensor";
  s.position = {1.61, 0.025, 0.015};
  sc.probes.push_back(s);
  const double H = 0.3, g = 9.81, tscale = std::sqrt(g / H), pscale = 1000.0 * g * H;
  // Reference percentiles: a triangular impact pulse peaking at 2 at T = 2.5.
  auto pulse = [](double T) { return std::max(0.0, 2.0 - 4.0 * std::fabs(T - 2.5)); };
  CsvTable ref;
  ref.header = {"t_sqrt_g_over_H", "p_over_rhogH_p2_5", "p_over_rhogH_median", "p_over_rhogH_p97_5"};
  for (int k = 0; k <= 500; ++k) {
    const double T = 0.01 * k;
    ref.rows.push_back({num(T), num(0.9 * pulse(T)), num(pulse(T)), num(1.1 * pulse(T))});
  }
  CheckSpec spec;
  spec.check = "wall_pressure";
  spec.sensor = "sensor";
  spec.filter_T = 0.05;
  // The run follows the median but has one sample 8x the peak at T = 2.6 (an acoustic spike).
  CsvTable probes;
  probes.header = {"step", "t [s]", "solver_wall [s]", "sensor_p [Pa]"};
  for (int k = 0; k <= 5000; ++k) {
    const double T = 0.001 * k;
    const double P = (k == 2600 ? 16.0 : pulse(T));
    probes.rows.push_back({num(k), num(T / tscale), num(0.0), num(P * pscale)});
  }
  const CheckResult r = runCheck(spec, sc, probes, ref);
  EXPECT_NEAR(metric(r, "peak_raw"), 16.0, 1e-6);
  // One spike of 16 among the ~51 samples of the window adds ~0.3; the pulse's own average
  // over +-0.025 lowers its top by 0.05.
  EXPECT_NEAR(metric(r, "peak"), 2.0, 0.4);
  EXPECT_LT(metric(r, "peak_error"), 20.0);
  // Without the spike the moving average keeps the peak within the averaging loss.
  probes.rows[2600][3] = num(pulse(2.6) * pscale);
  const CheckResult clean = runCheck(spec, sc, probes, ref);
  EXPECT_NEAR(metric(clean, "peak"), 1.95, 0.01);
  EXPECT_NEAR(metric(clean, "impact_T"), 2.025 + 0.001, 0.002);
}

// ---- basin_level -------------------------------------------------------------------------------

namespace {

// The CI basin of WaterJet.EmittedMassAndBasinLevel: a 9-point jet (Q = 0.9 l/s, U = 1 m/s) from
// 0.15 m into a 0.1 x 0.1 m container for 0.9 s; two gauges.
SceneConfig basinScene() {
  SceneConfig sc;
  sc.spacing = 0.01;
  sc.has_container = true;
  sc.container = BoxRegion{{0, 0, 0}, {0.1, 0.1, 0.2}};
  Emitter e;
  e.position = {0.05, 0.05, 0.15};
  e.direction = {0, 0, -1};
  e.radius = 0.015;
  e.volume_flow_rate = 0.0009;
  e.stop = 0.9;
  sc.emitters.push_back(e);
  for (const char* n : {"G1", "G2"}) {
    HeightGauge g;
    g.name = n;
    sc.gauges.push_back(g);
  }
  return sc;
}

// The level the check should expect, written out here: (E - R) dx^3 / A less Q times the
// overlap of [t - t_fall, t] with [start, stop], t_fall to the level itself.
double expectedLevel(const SceneConfig& sc, double emitted, double removed, double t) {
  const Emitter& e = sc.emitters[0];
  const NozzleLattice L = nozzleLattice(e, sc.spacing);
  const double cell = std::pow(sc.spacing, 3), A = 0.01, Q = L.volume_flow_rate;
  double h = 0;
  for (int it = 0; it < 200; ++it) {
    const double tf = fallTime(L.speed, e.position[2] - h, 9.81);
    const double air = Q * std::max(0.0, std::min(t, e.stop) - std::max(t - tf, e.start));
    h = ((emitted - removed) * cell - air) / A;
  }
  return h;
}

struct BasinRun {
  CsvTable probes;
  std::vector<double> t, h;  // the expected level at each row
};

// Samples every 10 ms up to 1.3 s; the gauges read h (1 + bias_k) (G1 +3% + bias, G2 -3% + bias:
// their mean is h (1 + bias)); `removed` particles gone from t = 0.5 s on.
BasinRun basinRun(const SceneConfig& sc, double bias, double removed, bool with_counts = true) {
  const Emitter& e = sc.emitters[0];
  const NozzleLattice L = nozzleLattice(e, sc.spacing);
  BasinRun r;
  r.probes.header = {"step", "t [s]", "solver_wall [s]", "G1_h [m]", "G2_h [m]"};
  if (with_counts)
    for (const char* c : {"fluid [1]", "emitted [1]", "removed [1]"}) r.probes.header.push_back(c);
  for (int k = 0; k <= 130; ++k) {
    const double t = 0.01 * k;
    const double em = double(L.perLayer() * std::size_t(layersBy(e, L, t)));
    const double rm = t >= 0.5 ? removed : 0.0;
    const double h = expectedLevel(sc, em, rm, t);
    std::vector<std::string> row{num(k), num(t), num(0.0), num(h * (1.03 + bias)),
                                 num(h * (0.97 + bias))};
    if (with_counts)
      for (double v : {em - rm, em, rm}) row.push_back(num(v));
    r.probes.rows.push_back(row);
    r.t.push_back(t);
    r.h.push_back(h);
  }
  return r;
}

CheckSpec basinSpec() {
  CheckSpec spec;
  spec.check = "basin_level";
  spec.target = 2.0;
  return spec;
}

}  // namespace

TEST(ValidateChecks, BasinLevelOfAPerfectRunIsZero) {
  const SceneConfig sc = basinScene();
  const BasinRun run = basinRun(sc, 0.0, 0.0);
  const CheckResult r = runCheck(basinSpec(), sc, run.probes, CsvTable{});
  EXPECT_LT(metric(r, "level_fill_max"), 1e-6);
  EXPECT_LT(metric(r, "level_settled_max"), 1e-6);
  // t_land: the first layer (1 m/s) falls 0.15 m in 0.1005 s.
  EXPECT_NEAR(metric(r, "t_land"), (std::sqrt(1 + 2 * 9.81 * 0.15) - 1) / 9.81, 1e-9);
  EXPECT_EQ(metric(r, "removed"), 0);
  EXPECT_EQ(r.curve.size(), run.probes.rows.size());
  EXPECT_EQ(r.curve_header, "t [s],h_model [m],h_gauges [m],error [%],phase");
  for (std::size_t i = 0; i < r.curve.size(); ++i) EXPECT_NEAR(r.curve[i][1], run.h[i], 1e-9);
  EXPECT_TRUE(r.note.empty()) << r.note;
}

TEST(ValidateChecks, BasinLevelThreePercentHighIsThreePercent) {
  const SceneConfig sc = basinScene();
  const CheckResult r = runCheck(basinSpec(), sc, basinRun(sc, 0.03, 0.0).probes, CsvTable{});
  EXPECT_NEAR(metric(r, "level_fill_max"), 3.0, 1e-6);
  EXPECT_NEAR(metric(r, "level_fill_mean"), 3.0, 1e-6);
  EXPECT_NEAR(metric(r, "level_settled_max"), 3.0, 1e-6);
  EXPECT_NEAR(metric(r, "level_settled_mean"), 3.0, 1e-6);
  // The target travels with the errors it bounds.
  EXPECT_EQ(r.metrics[0].name, "level_fill_max");
  EXPECT_EQ(r.metrics[0].target, 2.0);
  // 3% low is -3% on average, 3% at most.
  const CheckResult low = runCheck(basinSpec(), sc, basinRun(sc, -0.03, 0.0).probes, CsvTable{});
  EXPECT_NEAR(metric(low, "level_fill_max"), 3.0, 1e-6);
  EXPECT_NEAR(metric(low, "level_fill_mean"), -3.0, 1e-6);
}

TEST(ValidateChecks, BasinLevelSubtractsRemovedParticles) {
  const SceneConfig sc = basinScene();
  // 50 particles (0.05 l, 5 mm over the basin) gone from 0.5 s: the gauges read the lower level.
  BasinRun run = basinRun(sc, 0.0, 50.0);
  const CheckResult r = runCheck(basinSpec(), sc, run.probes, CsvTable{});
  EXPECT_LT(metric(r, "level_fill_max"), 1e-6);
  EXPECT_LT(metric(r, "level_settled_max"), 1e-6);
  EXPECT_EQ(metric(r, "removed"), 50);
  // Were they not subtracted, the level would be 5 mm (6% of the settled 8.1 cm) low.
  for (auto& row : run.probes.rows) row[7] = "0";
  const CheckResult ignored = runCheck(basinSpec(), sc, run.probes, CsvTable{});
  EXPECT_GT(metric(ignored, "level_settled_max"), 5.0);
}

TEST(ValidateChecks, BasinLevelIgnoresSamplesBeforeLandingSettlingAndShallow) {
  const SceneConfig sc = basinScene();
  CheckSpec spec = basinSpec();
  BasinRun run = basinRun(sc, 0.0, 0.0);
  // Defaults: filling from t_land + 2 t_land = 0.3015 s while the level is >= 4 dx; after the
  // jet from stop + t_fall(final level 8.1 cm) + 0.2 s = 0.9 + 0.039 + 0.2 s.
  const double t_land = (std::sqrt(1 + 2 * 9.81 * 0.15) - 1) / 9.81;
  const double fill_from = 3 * t_land;
  const double settled_from = 0.9 + fallTime(1.0, 0.15 - 0.081, 9.81) + 0.2;
  int n_fill = 0, n_settled = 0;
  for (std::size_t i = 0; i < run.t.size(); ++i) {
    const double t = run.t[i];
    const bool fill = t >= fill_from && t < 0.9 && run.h[i] >= 0.04;
    const bool settled = t >= settled_from;
    n_fill += fill, n_settled += settled;
    if (!fill && !settled) {  // garbage where nothing is compared: the gauges read 10x
      run.probes.rows[i][3] = num(10 * run.h[i] + 0.1);
      run.probes.rows[i][4] = num(10 * run.h[i] + 0.1);
    }
  }
  ASSERT_GT(n_fill, 10);
  ASSERT_GT(n_settled, 10);
  const CheckResult r = runCheck(spec, sc, run.probes, CsvTable{});
  EXPECT_LT(metric(r, "level_fill_max"), 1e-6);
  EXPECT_LT(metric(r, "level_settled_max"), 1e-6);
  EXPECT_EQ(metric(r, "level_samples"), n_fill + n_settled);
  int phase1 = 0, phase2 = 0;
  for (const auto& row : r.curve) phase1 += row[4] == 1, phase2 += row[4] == 2;
  EXPECT_EQ(phase1, n_fill);
  EXPECT_EQ(phase2, n_settled);
  // Explicit margins move the windows: from t_land + 0.5 s, and 0.105 s after the stop.
  spec.land_margin = 0.5;
  spec.settle = 0.105;
  spec.min_depth = 0;
  const CheckResult moved = runCheck(spec, sc, basinRun(sc, 0.0, 0.0).probes, CsvTable{});
  int m1 = 0, m2 = 0;
  for (double t : run.t) m1 += t >= t_land + 0.5 && t < 0.9, m2 += t >= 1.005;
  for (const auto& row : moved.curve) {
    if (row[4] == 1) {
      EXPECT_GE(row[0], t_land + 0.5);
    }
    if (row[4] == 2) {
      EXPECT_GE(row[0], 1.005);
    }
  }
  EXPECT_EQ(metric(moved, "level_samples"), m1 + m2);
  // A run that ended while filling: no settled figure, and the note says why.
  BasinRun early = basinRun(sc, 0.0, 0.0);
  early.probes.rows.resize(80);
  const CheckResult cut = runCheck(basinSpec(), sc, early.probes, CsvTable{});
  EXPECT_TRUE(std::isnan(metric(cut, "level_settled_max")));
  EXPECT_NE(cut.note.find("no sample after the jet"), std::string::npos) << cut.note;
}

TEST(ValidateChecks, BasinLevelWithoutCountsUsesTheFlowRate) {
  // No emitted column: V_out = Q t, up to one layer (9 dx^3 = 0.9 mm over A) below the counts.
  const SceneConfig sc = basinScene();
  const CheckResult r = runCheck(basinSpec(), sc, basinRun(sc, 0.0, 0.0, false).probes, CsvTable{});
  // (0.95 mm at the shallowest sample compared, 4 cm: the lower model level also falls longer.)
  EXPECT_LT(metric(r, "level_fill_max"), 100 * 0.001 / 0.04);
  EXPECT_GT(metric(r, "level_fill_max"), 1.0);
  EXPECT_NE(r.note.find("no emitted count"), std::string::npos);
}

TEST(ValidateChecks, BasinLevelNeedsEmitterContainerAndGauges) {
  SceneConfig sc = basinScene();
  EXPECT_EQ(basinSceneProblem(sc), "");
  sc.gauges.clear();
  EXPECT_NE(basinSceneProblem(sc).find("[[gauge]]"), std::string::npos);
  EXPECT_THROW(runCheck(basinSpec(), sc, basinRun(basinScene(), 0, 0).probes, CsvTable{}),
               std::runtime_error);
  sc = basinScene();
  sc.emitters.clear();
  EXPECT_NE(basinSceneProblem(sc).find("exactly one [[emitter]]"), std::string::npos);
  sc = basinScene();
  sc.has_container = false;
  EXPECT_NE(basinSceneProblem(sc).find("[container]"), std::string::npos);
  // A gauge the run did not write: the error names its column.
  sc = basinScene();
  sc.gauges[1].name = "G9";
  try {
    runCheck(basinSpec(), sc, basinRun(basinScene(), 0, 0).probes, CsvTable{});
    ADD_FAILURE() << "no error for a missing gauge column";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("G9_h"), std::string::npos) << e.what();
  }
}
