// libFuzzer target: bytes -> HDF5 file image (core driver) -> readCheckpointImage (format,
// version, shapes, per-dataset and attribute checksums). Any input must either give a
// CheckpointState or throw std::runtime_error naming the problem. Only our code is instrumented:
// the HDF5 library (Debian's build) is not, so memory errors inside HDF5 show only when they
// crash or touch instrumented memory.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "io/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const sph::CheckpointState st = sph::readCheckpointImage(data, size, "fuzz.h5");
    // A checkpoint that passed every check is consistent.
    const std::size_t n = st.particles.size();
    if (st.particles.id.size() != n || st.particles.kind.size() != n || st.particles.mass.size() != n)
      __builtin_trap();
  } catch (const std::runtime_error& e) {
    static const bool verbose = std::getenv("SPH_FUZZ_VERBOSE") != nullptr;  // for reproducers
    if (verbose) std::fprintf(stderr, "refused: %s\n", e.what());
  }
  return 0;
}
