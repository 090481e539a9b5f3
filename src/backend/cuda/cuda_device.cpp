// Device description for `sph info` and the run log.
#include <cuda_runtime.h>

#include <fmt/format.h>

#include "backend/backend.h"

namespace sph {

std::string cudaDeviceName(int device) {
  cudaDeviceProp prop{};
  if (cudaGetDeviceProperties(&prop, device) != cudaSuccess) {
    cudaGetLastError();
    return "unavailable";
  }
  std::string uuid;
  for (int i = 0; i < 16; ++i) {
    uuid += fmt::format("{:02x}", static_cast<unsigned char>(prop.uuid.bytes[i]));
    if (i == 3 || i == 5 || i == 7 || i == 9) uuid += '-';
  }
  return fmt::format("{} (sm_{}{}, {:.1f} GiB, {} SMs, GPU-{})", prop.name, prop.major, prop.minor,
                     double(prop.totalGlobalMem) / (1024.0 * 1024.0 * 1024.0),
                     prop.multiProcessorCount, uuid);
}

std::size_t cudaFreeMemory(int device) {
  std::size_t free_bytes = 0, total = 0;
  if (cudaSetDevice(device) != cudaSuccess || cudaMemGetInfo(&free_bytes, &total) != cudaSuccess) {
    cudaGetLastError();
    return 0;
  }
  return free_bytes;
}

}  // namespace sph
