// The frame hook of `sph run` (render.interval) and the renderer set-up shared with
// `sph render` and `sph bench --render`. Builds without EGL report a clear error instead.
// On several MPI ranks the frame is composited (render/compositor.h, render.compositing =
// "exact": rank 0 raycasts; "scalable": every rank raycasts its own surface, the images are
// depth-composited): every rank takes part in write(), rank 0 writes the PNG.
#pragma once

#include <mpi.h>

#include <memory>
#include <string>

#include "backend/backend.h"
#include "core/scene_config.h"

namespace sph::app {

// True when this build has the EGL renderer.
bool renderAvailable();
// Why not (for messages), "" when available.
std::string renderUnavailableReason();

// Per-frame stage times summed over the frames written (rank 0's), for the run's summary.
struct FrameTotals {
  long long frames = 0;
  double extract_ms = 0, field_ms = 0, composite_ms = 0, raycast_ms = 0, write_ms = 0;
};

class FrameWriter {
 public:
  // Frames go to <dir>/frame_NNNNNN.png; the GPU path when the backend is CUDA.
  // Throws ConfigError naming render.interval when the build has no renderer, and
  // std::runtime_error when no EGL context can be made.
  FrameWriter(const SceneConfig& cfg, const std::string& dir, Backend& backend);
  // Collective over comm when it has several ranks (the compositor); cuda_device: this rank's
  // device when the backend is CUDA, else -1. A failure throws on every rank.
  FrameWriter(const SceneConfig& cfg, const std::string& dir, Backend& backend, MPI_Comm comm,
              int cuda_device);
  ~FrameWriter();
  // Renders the backend's current state; returns the file written ("" on ranks other than 0).
  // Logs the frame's stage times. On several ranks collective; the ghosts must hold their
  // owners' positions (Simulation::refreshGhostPositions).
  std::string write(long long step, Backend& backend);
  std::string description() const;
  const FrameTotals& totals() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m;
};

}  // namespace sph::app
