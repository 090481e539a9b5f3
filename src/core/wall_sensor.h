// Wall pressure sensors with an area (probe.diameter > 0): a disc on a wall face (an inner face
// of the container, or a face of an obstacle), sampled at points on a square grid of half the
// particle spacing; the sensor reads the mean of the point pressures over the disc, as a
// transducer averages over its membrane. Shared by the scene checks (a disc must lie on a face)
// and the probes (solver/probes.h).
#pragma once

#include <vector>

#include "core/scene_config.h"

namespace sph {

// The axis (0, 1, 2) of the normal of the wall face that point p lies on, within tol of the
// face's plane and within its extent (padded by tol) in the other two axes: the container's inner
// faces (the top one only when the container is closed) and the obstacles' faces; the nearest
// such face when several qualify. -1 when p lies on none.
int wallFaceAxis(const SceneConfig& c, const Vec3d& p, double tol);

// Sample points of a disc of `diameter` centred at `centre` in the plane normal to `axis`: the
// points of a square grid of step `step` through the centre that lie within the disc (the centre
// alone when the disc is narrower than the grid).
std::vector<Vec3d> discPoints(const Vec3d& centre, int axis, double diameter, double step);

}  // namespace sph
