#include "core/run_checks.h"

#include <fmt/format.h>

#include <cmath>

namespace sph {

std::string timeAdvanceProblem(double time, double dt, double end_time, long long step,
                               long long max_steps, const std::string& dt_cause) {
  const std::string where = fmt::format("step {} (t = {:.9g} s)", step, time);
  const std::string cause = dt_cause.empty() ? "" : fmt::format(", set by {}", dt_cause);
  const char* keys = "check physics.gravity, eos.sound_speed_factor / eos.max_speed and "
                     "time.dt_max";
  if (!std::isfinite(dt) || !(dt > 0))
    return fmt::format("time step dt = {} s at {}{}: not a positive number; {}", dt, where, cause,
                       keys);
  if (!(time + dt > time))
    return fmt::format("time step dt = {:.3e} s at {}{} does not advance time (it is below the "
                       "resolution of t); {}",
                       dt, where, cause, keys);
  const double left = (end_time - time) / dt;
  if (max_steps <= 0 && left > kMaxSaneSteps)
    return fmt::format("time step dt = {:.3e} s at {}{} would need {:.3g} more steps to reach "
                       "time.end = {} s (more than {:.0e}); {}, or bound the run with "
                       "time.max_steps",
                       dt, where, cause, left, end_time, kMaxSaneSteps, keys);
  return "";
}

void checkTimeAdvances(double time, double dt, double end_time, long long step,
                       long long max_steps, const std::string& dt_cause) {
  const std::string m = timeAdvanceProblem(time, dt, end_time, step, max_steps, dt_cause);
  if (!m.empty()) throw TimeStepError(m);
}

std::string domainExitMessage(const SceneConfig& cfg, unsigned id, const double pos[3],
                              const double vel[3], long long step, double time) {
  static const char* axes[] = {"x", "y", "z"};
  const Vec3d &lo = cfg.domain.min, &hi = cfg.domain.max;
  std::string crossed, advice;
  for (int a = 0; a < 3; ++a) {
    const double extent = hi[a] - lo[a];
    // Room for a splash like this one: past the particle by a quarter of the extent, rounded.
    auto suggest = [&](double v) { return std::round(v * 100.0) / 100.0; };
    if (pos[a] > hi[a]) {
      crossed += fmt::format("{}through the {} = max face ({} = {:.4g} m > domain.max[{}] = {} m)",
                             crossed.empty() ? "" : ", ", axes[a], axes[a], pos[a], a, hi[a]);
      advice += fmt::format("{}domain.max[{}] = {} m to about {} m", advice.empty() ? "" : ", ", a,
                            hi[a], suggest(pos[a] + 0.25 * extent));
    } else if (pos[a] < lo[a]) {
      crossed += fmt::format("{}through the {} = min face ({} = {:.4g} m < domain.min[{}] = {} m)",
                             crossed.empty() ? "" : ", ", axes[a], axes[a], pos[a], a, lo[a]);
      advice += fmt::format("{}domain.min[{}] = {} m to about {} m", advice.empty() ? "" : ", ", a,
                            lo[a], suggest(pos[a] - 0.25 * extent));
    }
  }
  if (crossed.empty()) crossed = "(its position is not finite)";
  const double speed = std::sqrt(vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]);
  return fmt::format(
      "fluid particle {} left the domain at step {} (t = {:.6g} s) {}, at [{:.4g}, {:.4g}, {:.4g}] "
      "m moving at {:.3g} m/s [{:.3g}, {:.3g}, {:.3g}] (domain.outflow = \"stop\"). If this is "
      "a splash, give it room: change {}, or set domain.outflow = \"remove\" to take fluid that "
      "leaves the domain out of the run (counted); if the speed is unphysical, the run blew up: "
      "lower time.cfl",
      id, step, time, crossed, pos[0], pos[1], pos[2], speed, vel[0], vel[1], vel[2],
      advice.empty() ? "domain.min / domain.max" : advice);
}

}  // namespace sph
