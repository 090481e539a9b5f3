// Backend selection shared by `sph run` and `sph bench`.
#pragma once

#include <memory>
#include <string>

#include "backend/backend.h"

namespace sph::app {

// "auto": CUDA when a device is usable, else CPU (the reason is logged). "cuda" without a usable
// device is an error (ConfigError naming --backend).
std::unique_ptr<Backend> selectBackend(const std::string& which, int max_block_particles,
                                       bool gpu_debug, bool stage_timing = false);

}  // namespace sph::app
