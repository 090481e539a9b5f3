// The sph command line: run, render, bench, info, validate.
#include <mpi.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

#include "app/commands.h"
#include "core/build_info.h"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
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
      app.parse(argc, argv);
      if (app.got_subcommand("run")) code = run();
      else if (app.got_subcommand("info")) code = info();
      else if (app.got_subcommand("bench")) code = bench();
      else if (app.got_subcommand("render")) code = render();
      else if (app.got_subcommand("validate")) code = validate();
      else if (app.got_subcommand("estimate")) code = estimate();
    } catch (const CLI::ParseError& e) {
      code = app.exit(e);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      code = 1;
    }
  }
  MPI_Finalize();
  return code;
}
