// Messages of `sph run` that the step loops print, as free functions (tested in
// tests/unit/test_run_messages.cpp): the restart hint, the end-of-run summary of a restarted run,
// and the energy drift over the whole run.
#pragma once

#include <cstddef>
#include <string>

namespace sph::app {

// `s` quoted for a POSIX shell where it needs it (spaces, quotes, $, ...).
std::string shellQuote(const std::string& s);

// The command that continues a stopped run: the resolved scene the run wrote (OUT/scene.toml,
// which holds every --set override and --max-steps) in its own folder, so that it matches the
// checkpoint's scene hash however the run was started.
std::string restartCommand(const std::string& out);

// What `sph run` says at the end. Steps and output files count from the run's step 0;
// a restarted run also says what this invocation did.
struct RunTotals {
  long long first_step = 0;       // step this invocation started from (the checkpoint's; 0 new)
  long long last_step = 0;        // step reached
  double end_time = 0;            // simulated time reached (s)
  double wall = 0;                // wall-clock seconds of this invocation's stepping
  std::size_t particles = 0;      // all particles (walls included)
  long long outputs_total = 0;    // output steps in the series
  long long outputs_before = 0;   // of them, written before this invocation (restart)
  std::string out;                // output folder
};
std::string runDoneMessage(const RunTotals& t);

// (E_end - E_0) / |E_0| with E_0 = start_kinetic + start_potential, the energy of the run's
// step 0 (kept in the checkpoint since format 4); NaN when E_0 is unknown (NaN), 0 when E_0 = 0.
double wholeRunEnergyDrift(double start_kinetic, double start_potential, double end_energy);

}  // namespace sph::app
