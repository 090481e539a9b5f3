// Built when the CUDA backend is not compiled in.
#include "backend/backend.h"

namespace sph {

std::unique_ptr<Backend> makeCudaBackend(const BackendOptions&, std::string* why_not) {
  if (why_not) *why_not = "this build has no CUDA backend (configured with SPH_ENABLE_CUDA=OFF "
                          "or no CUDA compiler found)";
  return nullptr;
}

int cudaDeviceCount(std::string* why_not) {
  if (why_not) *why_not = "this build has no CUDA backend";
  return 0;
}

}  // namespace sph

namespace sph {
std::string cudaDeviceName(int) { return "none"; }
std::size_t cudaFreeMemory(int) { return 0; }
}  // namespace sph
