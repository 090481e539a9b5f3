// Backend selection shared by `sph run` and `sph bench`.
#pragma once

#include <memory>
#include <string>

#include "backend/backend.h"
#include "core/scene_config.h"
#include "io/hdf5_writer.h"
#include "core/scene_config.h"

namespace sph::app {

// "auto": CUDA when a device is usable, else CPU (the reason is logged). "cuda" without a usable
// device is an error (ConfigError naming --backend). prune_candidates: BackendOptions'.
std::unique_ptr<Backend> selectBackend(const std::string& which, int max_block_particles,
                                       bool gpu_debug, bool stage_timing = false,
                                       int threads_per_particle = 2,
                                       bool prune_candidates = true);

// Output folder preparation and atomic text files (cmd_run.cpp), shared with the MPI driver.
void prepareOutputDir(const std::string& dir, bool overwrite);
void writeText(const std::string& path, const std::string& text);

// `sph run` on any number of MPI ranks (run_loop.cpp): the one run loop.
struct RunOptions {
  std::string scene_path, out, backend = "auto";
  bool overwrite = false, gpu_debug = false, quiet = false;
  std::string restart;  // --restart: "latest", a checkpoint file, or "" for a new run
};
int runScene(const SceneConfig& cfg, const RunOptions& opt);

// Run metadata for the output files (version, git hash, hash of the resolved scene text).
RunMetadata runMetadata(const SceneConfig& cfg, const std::string& resolved_toml,
                        const std::string& backend);
// Which optional fields the scene's output.fields asks for.
OutputFields outputFields(const SceneConfig& cfg);

}  // namespace sph::app
