// libFuzzer target over the checkpoint reader. Default (fuzz_checkpoint): the bytes of a file as
// readCheckpoint sees them -> readCheckpointBytes (trailer, whole-file checksum, then the HDF5
// image). With SPH_FUZZ_IMAGE (fuzz_checkpoint_image): the HDF5 part directly ->
// readCheckpointImage (format 4: version, shapes, per-dataset and attribute checksums, the scene
// text as a dataset whose claimed length is bounded by the image), so that HDF5 parses mutated
// bytes. Any input must either give a CheckpointState or throw
// std::runtime_error naming the problem. Only our code is instrumented: the HDF5 library
// (Debian's build) is not, so memory errors inside HDF5 show only where they touch memory ASan
// watches (as the use-after-free in H5Aexists found here did).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "io/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
#ifdef SPH_FUZZ_IMAGE
    const sph::CheckpointState st = sph::readCheckpointImage(data, size, "fuzz.h5");
#else
    const sph::CheckpointState st = sph::readCheckpointBytes(data, size, "fuzz.h5");
#endif
    // A checkpoint that passed every check is consistent.
    const std::size_t n = st.particles.size();
    if (st.particles.id.size() != n || st.particles.kind.size() != n || st.particles.mass.size() != n)
      __builtin_trap();
    // The scene text (a dataset since format 4) cannot be longer than the bytes it came from.
    if (st.scene_toml.size() > size || st.scene_toml.size() > sph::kMaxCheckpointSceneBytes)
      __builtin_trap();
  } catch (const std::runtime_error& e) {
    static const bool verbose = std::getenv("SPH_FUZZ_VERBOSE") != nullptr;  // for reproducers
    if (verbose) std::fprintf(stderr, "refused: %s\n", e.what());
  }
  return 0;
}
