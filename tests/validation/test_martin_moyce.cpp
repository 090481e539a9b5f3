// Dam-break surge front against Martin & Moyce 1952 (n^2 = 2) at a coarse resolution that CI can
// afford: a / dx = 10 on the thin slab of configs/validation/martin_moyce.toml (1,000 fluid
// particles). The front (the scene's probes.surge_front, read through ProbeSet as `sph run`
// writes it) must lie within 15% of every measurement with T = t sqrt(2 g / a) <= 3. At this
// resolution the worst point is T = 1.2 (front ~13% ahead: the measured front starts late, the
// gate of the experiment takes time to lift), the error near T = 3 is ~2%.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/config.h"
#include "core/scene.h"
#include "solver/probes.h"
#include "solver/solver.h"

using namespace sph;

namespace {

struct Point {
  double T, Z;
};

// tests/validation/data/martin_moyce_1952_surge_front_n2_2.csv (both column sizes).
std::vector<Point> martinMoyce() {
  std::ifstream f(std::string(SPH_SOURCE_DIR) +
                  "/tests/validation/data/martin_moyce_1952_surge_front_n2_2.csv");
  std::vector<Point> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("series", 0) == 0) continue;
    std::stringstream ss(line);
    std::string series, T, Z;
    std::getline(ss, series, ',');
    std::getline(ss, T, ',');
    std::getline(ss, Z, ',');
    out.push_back(Point{std::stod(T), std::stod(Z)});
  }
  return out;
}

}  // namespace

TEST(MartinMoyce, SurgeFrontWithin15PercentAtADx10) {
  const auto data = martinMoyce();
  ASSERT_EQ(data.size(), 25u);
  const std::string path = std::string(SPH_SOURCE_DIR) + "/configs/validation/martin_moyce.toml";
  SceneConfig cfg = loadScene(path, {"output.interval=0", "particles.spacing=0.02"});
  const double a = cfg.fluids[0].box.max[0] - cfg.fluids[0].box.min[0];
  const double scale = std::sqrt(2 * std::abs(cfg.gravity[2]) / a);
  Scene scene = buildScene(cfg);
  ASSERT_EQ(scene.n_fluid, 1000u);
  ProbeSet probes(cfg, scene.phys);
  ASSERT_EQ(probes.columns().at(0), "front [m]");
  Simulation sim(std::move(scene), makeCpuBackend(BackendOptions{}));
  sim.initialise();
  std::vector<Point> front{{0.0, probes.evaluate(sim.snapshot())[0] / a}};
  EXPECT_NEAR(front[0].Z, 1.0, 1e-6);  // the column's face
  const double T_end = 3.0;
  while (sim.time() * scale < T_end + 0.05) {
    sim.step();
    if (sim.stepCount() % 5) continue;
    front.push_back(Point{sim.time() * scale, probes.evaluate(sim.snapshot())[0] / a});
  }
  int checked = 0;
  double worst = 0;
  for (const Point& p : data) {
    if (p.T > T_end) continue;
    std::size_t k = 1;
    while (k + 1 < front.size() && front[k].T < p.T) ++k;
    const Point& lo = front[k - 1];
    const Point& hi = front[k];
    const double Z = lo.Z + (hi.Z - lo.Z) * (p.T - lo.T) / (hi.T - lo.T);
    const double err = (Z - p.Z) / p.Z;
    worst = std::max(worst, std::abs(err));
    EXPECT_LT(std::abs(err), 0.15) << "T = " << p.T << ": Z = " << Z << ", measured " << p.Z;
    ++checked;
  }
  EXPECT_EQ(checked, 9);
  std::printf("    Martin & Moyce at a/dx = 10: %d measurements with T <= %.1f, worst |Z - Z_mm| / "
              "Z_mm = %.1f%%, %lld steps\n",
              checked, T_end, 100 * worst, sim.stepCount());
}
