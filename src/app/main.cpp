// The sph command line: run, render, bench, info, validate.
// Exit codes (README "Limits and exit codes"): 0 success, 1 internal error, 2 bad input (every
// usage error: an unknown option or subcommand, a bad option value, a bare `sph`, a bad scene or
// output folder), 3 numerical trouble. Under mpirun, usage and scene errors print on rank 0 only.
#include <mpi.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <sstream>

#include "app/commands.h"
#include "app/run_control.h"
#include "core/build_info.h"
#include "core/config.h"
#include "core/log.h"
#include "core/mpi_check.h"

int main(int argc, char** argv) {
  sph::app::installStopHandlers();  // before MPI and the scene: a stop signal in start-up is kept
  // FUNNELED: the CPU backend's passes let the main thread (OpenMP thread 0) test messages in
  // flight (Backend::setPassProgress) while the other threads compute.
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  const int rank = sph::mpiRank(), ranks = sph::mpiSize();
  // Scene and usage errors are the same on every rank: one message, from rank 0 (see log.h).
  sph::setLogRanks(rank, ranks);
  int code = 0;
  {
    CLI::App app{"sph " SPH_VERSION " - SPH free-surface water on GPUs (Goswami et al. 2010)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string(SPH_VERSION " (git " SPH_GIT_HASH ")"));
    app.footer("Run 'sph run --help' for every scene key with its unit and default.");
    auto run = sph::app::addRunCommand(app);
    auto info = sph::app::addInfoCommand(app);
    auto bench = sph::app::addBenchCommand(app);
    auto render = sph::app::addRenderCommand(app);
    auto validate = sph::app::addValidateCommand(app);
    auto estimate = sph::app::addEstimateCommand(app);
    try {
      if (argc <= 1) {
        // A bare `sph`: the usage, and the exit code of a usage error.
        if (rank == 0) std::fprintf(stderr, "%s", app.help().c_str());
        code = 2;
      } else {
        app.parse(argc, argv);
        if (app.got_subcommand("run")) code = run();
        else if (app.got_subcommand("info")) code = info();
        else if (app.got_subcommand("bench")) code = bench();
        else if (app.got_subcommand("render")) code = render();
        else if (app.got_subcommand("validate")) code = validate();
        else if (app.got_subcommand("estimate")) code = estimate();
      }
    } catch (const CLI::ParseError& e) {
      // --help and --version are "parse errors" with exit code 0; every other one is a usage
      // error: exit 2 (CLI11's own codes, 100-120, are not ours to promise).
      std::ostringstream out, err;
      const int cli_code = app.exit(e, out, err);
      if (rank == 0) {
        std::fputs(out.str().c_str(), stdout);
        std::fputs(err.str().c_str(), stderr);
      }
      code = cli_code == 0 ? 0 : 2;
    } catch (const sph::ConfigError& e) {
      sph::logError(e.what());  // bad input a subcommand refused (bench, render, validate)
      code = 2;
    } catch (const std::exception& e) {
      // Not a shared decision: every rank that fails says so, with its rank.
      if (ranks > 1) std::fprintf(stderr, "error: rank %d of %d: %s\n", rank, ranks, e.what());
      else std::fprintf(stderr, "error: %s\n", e.what());
      code = 1;
    }
  }
  MPI_Finalize();
  return code;
}
