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

// Loads a scene file and applies --set overrides ("section.key=value", value in TOML syntax;
// a bare word is taken as a string). Throws ConfigError with a message naming file and key.
SceneConfig loadScene(const std::string& path, const std::vector<std::string>& overrides = {});

// Parses scene text (path is used in messages only).
SceneConfig parseScene(const std::string& toml_text, const std::string& path,
                       const std::vector<std::string>& overrides = {});

// The fully resolved scene (every key, defaults filled in) as TOML that loadScene reads back
// to an identical SceneConfig.
std::string resolvedSceneToml(const SceneConfig& scene);

// Hex digest (64-bit FNV-1a) of a text, used for the scene hash in run metadata.
std::string hashText(const std::string& text);

// Every scene key with type, unit, default, range and a one-line description, for --help.
std::string schemaHelp();

}  // namespace sph
