// What the raycaster reports about a frame, without GL (FrameTimes carries it).
#pragma once

#include <cstdint>

namespace sph {

// What the rays took (Raycaster::countSamples): rays that took at least one sample, samples
// that read the field (the fixed step's loop body), skips (each leaving out one or more samples:
// raycast.frag.glsl's empty-space skipping) and the fixed-step samples covered (what the fixed
// step would have taken on the same rays).
struct RaySamples {
  std::uint64_t rays = 0, samples = 0, skips = 0, steps = 0;
};

// The parts of Raycaster::render(): GPU time of each pass (GL timer queries) and the wall time
// of the read-back (after the GPU has finished), ms.
struct RaycastParts {
  double skip_grids_ms = 0, bounds_ms = 0, rays_ms = 0, readback_ms = 0;
};

}  // namespace sph
