// SPH_NEED_GPU(): at the top of a GPU test, skips it when no usable CUDA device is found, or
// fails it when SPH_REQUIRE_GPU=1 (the GPU machine), so GPU tests never pass by skipping there.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "backend/backend.h"

namespace sph::test {

inline bool requireGpu() {
  const char* v = std::getenv("SPH_REQUIRE_GPU");
  return v && std::string(v) == "1";
}

}  // namespace sph::test

#define SPH_NEED_GPU()                                                                   \
  do {                                                                                   \
    std::string why_;                                                                    \
    if (::sph::cudaDeviceCount(&why_) == 0) {                                            \
      if (::sph::test::requireGpu()) FAIL() << "SPH_REQUIRE_GPU=1 but no usable GPU: " << why_; \
      GTEST_SKIP() << "no usable GPU: " << why_;                                          \
    }                                                                                    \
  } while (0)
