// sph info: build features and devices.
#include <omp.h>

#include <fmt/format.h>

#include "app/commands.h"
#include "backend/backend.h"
#include "core/build_info.h"
#include "io/catalyst_adaptor.h"
#include "io/hdf5_writer.h"

namespace sph::app {

std::function<int()> addInfoCommand(CLI::App& app) {
  app.add_subcommand("info", "Print build features and available devices");
  return []() {
    fmt::print("sph {} (git {})\n", SPH_VERSION, SPH_GIT_HASH);
    fmt::print("  HDF5          : {}\n", hdf5Description());
    fmt::print("  OpenMP threads: {}\n", omp_get_max_threads());
#ifdef SPH_HAVE_CUDA
    fmt::print("  CUDA backend  : built in\n");
#else
    fmt::print("  CUDA backend  : not built\n");
#endif
    std::string why;
    const int n = cudaDeviceCount(&why);
    if (n > 0) {
      for (int d = 0; d < n; ++d) fmt::print("  GPU {}         : {}\n", d, cudaDeviceName(d));
    } else {
      fmt::print("  GPUs          : none ({})\n", why);
    }
    fmt::print("  backends      : cpu{}\n", n > 0 ? ", cuda" : "");
    fmt::print("  Catalyst      : {}\n", CatalystAdaptor::description());
    return 0;
  };
}

}  // namespace sph::app
