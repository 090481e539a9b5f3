// sph.wall_density (kernels/pair_terms.cuh, extrapolatedWallDensity): fluid next to a wall reads
// the density of the water it is part of.
//  - Compressed lattice: water compressed by 0.6% (about the floor of the hydrostatic tank at
//    c0 = 10 sqrt(2 g H)) on a rest-lattice floor. With "rest" the layers within a support radius
//    of the floor read up to 0.155% less than the water above them; "extrapolated" 0.039%. One
//    density pass: exact geometry, no dynamics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/scene.h"
#include "solver/solver.h"

using namespace sph;

namespace {

// A wide tank, so that the centre columns are more than a support radius from the side walls.
const char* kWideTank = R"(
[scene]
name = "wide_tank"
[domain]
min = [-0.1, -0.1, -0.1]
max = [0.5, 0.5, 0.4]
[particles]
spacing = 0.02
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.4, 0.2]
[container]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.4, 0.3]
[physics]
gravity = [0.0, 0.0, 0.0]
)";

struct FloorProfile {
  double worst_near_floor = 0;  // max |rho - rho_interior| / rho0 within 2h of the floor
  double interior = 0;          // (rho_interior - rho_water) / rho0: the water more than 2h
                                // from any wall (the mean), against rho0 / (1 - eps)
};

// The fluid compressed vertically towards the floor by the factor 1 - eps (density / (1 - eps)),
// the walls where the scene put them; one density pass.
FloorProfile compressedFloor(const std::string& wall_density, double eps) {
  SceneConfig cfg = parseScene(kWideTank, "wide_tank.toml", {"sph.wall_density=" + wall_density});
  Scene scene = buildScene(cfg);
  ParticleStore& s = scene.particles;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.kind[i] == kFluid) s.z[i] = float(double(s.z[i]) * (1.0 - eps));
  auto cpu = makeCpuBackend(BackendOptions{});
  cpu->setParams(scene.phys, scene.surf);
  cpu->upload(s);
  cpu->buildNeighbours();
  cpu->computeFluidDensity(Pieces::kAll);
  ParticleStore out;
  cpu->download(out);
  const double rho0 = cfg.rest_density, R = 2.0 * double(scene.phys.h);
  const double top = (cfg.fluids[0].box.max[2]) * (1.0 - eps);
  const double rho_water = rho0 / (1.0 - eps);
  FloorProfile f;
  double sum = 0;
  int n = 0;
  std::vector<double> floor;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out.kind[i] != kFluid) continue;
    const double side = std::min({double(out.x[i]), 0.4 - out.x[i], double(out.y[i]), 0.4 - out.y[i]});
    if (side < R || top - out.z[i] < R) continue;  // side walls, free surface
    const double e = (out.rho[i] - rho_water) / rho0;
    if (out.z[i] < R) floor.push_back(e);
    else sum += e, ++n;
  }
  EXPECT_GT(n, 100);
  EXPECT_GT(floor.size(), 100u);
  f.interior = sum / std::max(n, 1);
  for (const double e : floor) f.worst_near_floor = std::max(f.worst_near_floor, std::fabs(e - f.interior));
  return f;
}

}  // namespace

TEST(WallDensity, CompressedWaterOnARestFloor) {
  const double eps = 0.006;
  const FloorProfile rest = compressedFloor("rest", eps);
  const FloorProfile extr = compressedFloor("extrapolated", eps);
  // The interior is the plain summation in both: the same water, the same density.
  EXPECT_EQ(rest.interior, extr.interior);
  EXPECT_NEAR(rest.interior, 0.0, 2e-4);  // -0.0115%: the lattice sum, vertically compressed
  // At the floor the wall counts at rho0 with "rest": the water there reads low (0.155%).
  EXPECT_GT(rest.worst_near_floor, 1e-3) << "rest: the deficit this test is about";
  // Extrapolated: 0.039% (what is left is the first gap, dx/2 + dx (1 - eps)/2 wide).
  EXPECT_LT(extr.worst_near_floor, 6e-4) << "extrapolated: within 0.06% of the water above";
}
