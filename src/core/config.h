// Scene files: TOML parsed with toml++, checked against the schema (schema.cpp) and turned into
// the plain SceneConfig. Errors name the file, the key and the value, and suggest the nearest
// valid key for a misspelt one.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "core/scene_config.h"

namespace sph {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Scene limits (README "Limits and exit codes"): far beyond real scenes, there so that a hostile
// or runaway file gets a clear error instead of minutes of parsing and quadratic checks.
constexpr std::size_t kMaxSceneFileBytes = std::size_t(16) << 20;  // scene file / text
constexpr std::size_t kMaxFluidBoxes = 4096;                        // [[fluid]] tables
constexpr std::size_t kMaxProbes = 4096;                            // [[probe]] + [[gauge]] tables
constexpr std::size_t kMaxEmitters = 64;                            // [[emitter]] tables
constexpr std::size_t kMaxNozzleParticles = std::size_t(1) << 20;  // lattice points, all nozzles
constexpr std::size_t kMaxSceneNameLength = 64;                     // scene.name
// The rest lattice must give every fluid particle at least this many neighbours within the
// kernel support 2h (h_factor >= 0.71; the default 1.2 gives 56).
constexpr int kMinLatticeNeighbours = 18;

// Number of other lattice points strictly within the support radius 2 h_factor spacings of a
// point of the cubic lattice (the neighbours of a particle at rest in the bulk).
int latticeNeighbours(double h_factor);

// "" when `name` is a valid scene.name (one path component: 1-64 of A-Z a-z 0-9 . _ -, not
// starting with '.' or '-'), else what is wrong with it.
std::string sceneNameProblem(const std::string& name);

// Loads a scene file and applies --set overrides ("section.key=value", value in TOML syntax;
// a bare word is taken as a string). Throws ConfigError with a message naming file and key.
SceneConfig loadScene(const std::string& path, const std::vector<std::string>& overrides = {});

// Parses scene text (path is used in messages only).
SceneConfig parseScene(const std::string& toml_text, const std::string& path,
                       const std::vector<std::string>& overrides = {});

// The fully resolved scene (every key, defaults filled in) as TOML that loadScene reads back
// to an identical SceneConfig.
// legacy_hash: leave out the keys added after checkpoint format 4 (domain.outflow, sph.density,
// sph.density_diffusion, sph.density_diffusion_coefficient, sph.wall_density, render.compositing,
// render.depth_compositing, probe.diameter)
// while they hold their defaults, so that the restart hash of a scene that does not use them is
// the one a format-4 checkpoint recorded (app/run_control.h: restartSceneHash).
std::string resolvedSceneToml(const SceneConfig& scene, bool legacy_hash = false);

// Hex digest (64-bit FNV-1a) of a text, used for the scene hash in run metadata.
std::string hashText(const std::string& text);

// Every scene key with type, unit, default, range and a one-line description, for --help.
std::string schemaHelp();

}  // namespace sph
