// Private to the scene reader (config.cpp, config_checks.cpp): the error context of one
// scene file and the cross checks that run after every key has been read.
#pragma once

#include <fmt/format.h>
#include <toml++/toml.h>

#include <map>
#include <string>

#include "core/config.h"

namespace sph::config_detail {

inline std::string vecText(const Vec3d& v) { return fmt::format("[{}, {}, {}]", v[0], v[1], v[2]); }

struct Context {
  std::string path;
  std::map<std::string, std::string> override_text;  // full key -> the --set text that set it

  std::string where(const std::string& key, const toml::source_region* src) const {
    auto it = override_text.find(key);
    if (it != override_text.end()) return fmt::format(" (from --set {})", it->second);
    if (src && src->begin.line > 0) return fmt::format(" (line {})", src->begin.line);
    return "";
  }
  [[noreturn]] void failRaw(const std::string& msg) const {
    throw ConfigError(fmt::format("{}: {}", path, msg));
  }
  [[noreturn]] void fail(const std::string& key, const std::string& msg,
                         const toml::node* n = nullptr) const {
    throw ConfigError(
        fmt::format("{}: {}: {}{}", path, key, msg, where(key, n ? &n->source() : nullptr)));
  }
};

// Checks across keys (boxes inside the domain, fluid clear of walls and obstacles, probes,
// neighbours per particle); the first problem throws ConfigError naming the key.
void crossChecks(const Context& cx, const SceneConfig& c);

}  // namespace sph::config_detail
