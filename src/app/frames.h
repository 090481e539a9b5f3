// The frame hook of `sph run` (render.interval) and the renderer set-up shared with
// `sph render` and `sph bench --render`. Builds without EGL report a clear error instead.
#pragma once

#include <memory>
#include <string>

#include "backend/backend.h"
#include "core/scene_config.h"

namespace sph::app {

// True when this build has the EGL renderer.
bool renderAvailable();
// Why not (for messages), "" when available.
std::string renderUnavailableReason();

class FrameWriter {
 public:
  // Frames go to <dir>/frame_NNNNNN.png; the GPU path when the backend is CUDA.
  // Throws ConfigError naming render.interval when the build has no renderer, and
  // std::runtime_error when no EGL context can be made.
  FrameWriter(const SceneConfig& cfg, const std::string& dir, Backend& backend);
  ~FrameWriter();
  // Renders the backend's current state; returns the file written.
  std::string write(long long step, Backend& backend);
  std::string description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m;
};

}  // namespace sph::app
