// Pieces of `sph validate` (cmd_validate.cpp) shared with its plot and process helpers
// (validate_plots.cpp): the suite, the result of one run, gnuplot scripts, child processes.
#pragma once

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "app/validate_checks.h"

namespace sph::app {

struct CaseSpec {
  std::string name, scene;  // scene: absolute path
  CheckSpec check;
  std::vector<double> spacings;
  double end = 0;  // time.end override (0 = the scene's)
  std::vector<std::string> sets;
  std::vector<std::string> solvers;  // the case's own solvers (empty: the suite's)
  double timeout = 0;                // per run (s), 0 = the suite's
};

struct Suite {
  std::string name, description, path, backend = "auto";
  std::vector<std::string> solvers{"wcsph"};
  double timeout = 0;  // per run (s), 0 = none
  std::vector<CaseSpec> cases;
  // The solvers a case runs: its own list when it has one, else the suite's.
  const std::vector<std::string>& solversOf(const CaseSpec& c) const {
    return c.solvers.empty() ? solvers : c.solvers;
  }
};

struct RunResult {
  std::string id, case_name, solver;
  double spacing = 0;
  std::size_t n_fluid = 0, n_all = 0;  // at the start; open scenes: at the end (probes.csv)
  std::string status = "ok";  // ok | failed (...) | scene error | timeout | check error
  long long steps = 0;
  double sim_time = 0, solver_wall = kNaN, process_wall = 0;
  CheckResult check;
  double wallPerSimSecond() const { return sim_time > 0 ? solver_wall / sim_time : kNaN; }
  // A finished run's primary error (failed runs are tabulated but not plotted or judged).
  bool hasError() const {
    return status == "ok" && !check.metrics.empty() && std::isfinite(check.metrics[0].value) &&
           std::isfinite(wallPerSimSecond());
  }
};

// Runs argv (argv[0] searched on the PATH when it has no '/') with stdout and stderr appended to
// `log`, in `cwd` when given; kills it with SIGTERM after `timeout` s (0 = never). Returns "ok",
// "exit N", "signal N", "timeout" or why it could not start; the exit code goes to *code.
std::string spawnAndWait(const std::vector<std::string>& argv, const std::string& log,
                         double timeout, int* code, const std::string& cwd = "");
// The gnuplot executable (a path, or a name searched on the PATH); "" when not found.
std::string findGnuplot(const std::string& name);

std::string fmtNum(double v, int digits = 4);  // "-" for nan
std::string spacingTag(double dx);             // "dx0.005"
void writeFile(const std::filesystem::path& p, const std::string& text);

// gnuplot scripts (run from REPORT/plots): a case's quantity against its reference, and its
// primary error against wall-clock time per simulated second (one curve per solver).
void writeReferencePoints(const CaseSpec& c, const CsvTable& ref, const std::filesystem::path& out);
std::string quantityPlot(const CaseSpec& c, const std::vector<const RunResult*>& runs);
std::string costPlot(const CaseSpec& c, const Metric& m, const std::vector<std::string>& solvers);
// wall_pressure: one panel per digitised series whose name is a probe of the runs (their curves'
// columns); writes reference/<case>__<series>.csv; "" when no series matches.
std::string sensorsPlot(const CaseSpec& c, const CsvTable& digitised,
                        const std::vector<const RunResult*>& runs, const std::filesystem::path& ref_dir);

// report.md carries the "plots not made yet" note between these markers.
extern const char* const kPlotsMissingBegin;
extern const char* const kPlotsMissingEnd;
// Runs every REPORT/plots/*.gp; returns how many failed (each logged).
int makePlots(const std::filesystem::path& report, const std::string& gnuplot);
// Removes the note from report.md once the PNGs exist.
void finishMarkdown(const std::filesystem::path& report);

}  // namespace sph::app
