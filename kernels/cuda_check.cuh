// Error checks for the CUDA runtime and CUB (STYLE.md 8): every runtime/CUB call goes through
// CUDA_CHECK, every kernel launch is followed by CUDA_CHECK_LAUNCH. Both throw
// std::runtime_error naming file:line, the failing expression and cudaGetErrorString.
// Host code only (included by the .cu launchers and by src/backend/cuda/cuda_backend.cpp).
#pragma once

#include <cuda_runtime.h>

#include <stdexcept>
#include <string>

namespace sph {

[[noreturn]] inline void throwCudaError(cudaError_t e, const char* expr, const char* file,
                                        int line) {
  throw std::runtime_error(std::string(file) + ":" + std::to_string(line) + ": CUDA error " +
                           std::to_string(int(e)) + " (" + cudaGetErrorName(e) + ": " +
                           cudaGetErrorString(e) + ") in " + expr);
}

}  // namespace sph

#define CUDA_CHECK(expr)                                                         \
  do {                                                                           \
    const cudaError_t sph_cuda_err_ = (expr);                                    \
    if (sph_cuda_err_ != cudaSuccess)                                            \
      ::sph::throwCudaError(sph_cuda_err_, #expr, __FILE__, __LINE__);           \
  } while (0)

// After every <<<...>>>: launch-configuration errors surface here; asynchronous faults surface
// at the next synchronisation (or immediately with BackendOptions::gpu_debug).
#define CUDA_CHECK_LAUNCH() CUDA_CHECK(cudaGetLastError())
