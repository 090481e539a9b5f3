#include "app/run_messages.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <string_view>

namespace sph::app {

std::string shellQuote(const std::string& s) {
  const bool plain = !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || std::string_view("/._-+=:,@").find(c) !=
                                                               std::string_view::npos;
  });
  if (plain) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string restartCommand(const std::string& out) {
  const std::string dir = out.empty() ? "." : out;
  return fmt::format("sph run {} --out {} --restart latest", shellQuote(dir + "/scene.toml"),
                     shellQuote(dir));
}

std::string runDoneMessage(const RunTotals& t) {
  const long long steps = t.last_step - t.first_step;
  const double wall = std::max(t.wall, 1e-9);
  const std::string restarted =
      t.first_step > 0 ? fmt::format(" (this run: {} steps from step {})", steps, t.first_step) : "";
  const std::string outputs =
      t.outputs_before > 0
          ? fmt::format("{} output steps in {}/series.xdmf ({} written by this run)",
                        t.outputs_total, t.out, t.outputs_total - t.outputs_before)
          : fmt::format("{} output steps in {}/series.xdmf", t.outputs_total, t.out);
  return fmt::format("done: {} steps to t = {:.4f} s{} in {:.3f} s ({:.1f} steps/s, {:.3g} "
                     "particle-steps/s); {}",
                     t.last_step, t.end_time, restarted, t.wall, double(steps) / wall,
                     double(t.particles) * double(steps) / wall, outputs);
}

double wholeRunEnergyDrift(double start_kinetic, double start_potential, double end_energy) {
  const double e0 = start_kinetic + start_potential;
  if (std::isnan(e0)) return std::numeric_limits<double>::quiet_NaN();
  if (e0 == 0) return 0;
  return (end_energy - e0) / std::abs(e0);
}

}  // namespace sph::app
