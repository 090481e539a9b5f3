// libFuzzer target: scene text -> parseScene (TOML with toml++, schema validation) -> SceneConfig.
// Any input must either give a SceneConfig or throw ConfigError; for a valid scene the resolved
// TOML must parse back to a scene that resolves to the same text (the round trip the run
// folder's scene.toml and the checkpoint scene hash rely on). Anything else (a crash, another
// exception type, an ASan report, a broken round trip) is a bug.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  sph::SceneConfig cfg;
  try {
    cfg = sph::parseScene(text, "fuzz.toml");
  } catch (const sph::ConfigError&) {
    return 0;  // rejected with a message: fine
  }
  const std::string resolved = sph::resolvedSceneToml(cfg);
  sph::SceneConfig again;
  try {
    again = sph::parseScene(resolved, "resolved.toml");
  } catch (const sph::ConfigError& e) {
    std::fprintf(stderr, "resolved scene does not parse back: %s\n%s\n", e.what(), resolved.c_str());
    std::abort();
  }
  if (sph::resolvedSceneToml(again) != resolved) {
    std::fprintf(stderr, "resolved scene round trip differs:\n%s\n", resolved.c_str());
    std::abort();
  }
  return 0;
}
