// Subcommands of the sph executable (run, info, bench, validate). Each add* function registers its subcommand on the app and
// returns the function that runs it (returning the process exit code).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace sph::app {

std::function<int()> addRunCommand(CLI::App& app);
std::function<int()> addInfoCommand(CLI::App& app);
std::function<int()> addBenchCommand(CLI::App& app);
std::function<int()> addRenderCommand(CLI::App& app);
std::function<int()> addValidateCommand(CLI::App& app);
std::function<int()> addEstimateCommand(CLI::App& app);

}  // namespace sph::app
