// Checks and messages of the step loop that need nothing of the solver: a time step that does
// not advance time (or would need an absurd number of steps), and the message for a particle
// that left the domain. Free functions, so that the solver and both drivers share them; see
// README "Limits and exit codes".
#pragma once

#include <stdexcept>
#include <string>

#include "core/scene_config.h"

namespace sph {

// A run estimated at more steps than this is refused (1e9 steps: weeks on a GPU even for a small
// scene); time.max_steps > 0 bounds a run explicitly and lifts it.
constexpr double kMaxSaneSteps = 1e9;

class TimeStepError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "" when a step of `dt` from `time` advances time and the rest of the run, (end_time - time) /
// dt steps, stays within kMaxSaneSteps (or max_steps > 0 bounds it); else the message, naming
// the step, dt, what set it (`dt_cause`, e.g. "time.dt_max = 1e-12 s" or "the force bound
// 0.25 sqrt(h / |a|max) with |a|max = 3e9 m/s^2") and the scene keys to look at.
std::string timeAdvanceProblem(double time, double dt, double end_time, long long step,
                               long long max_steps, const std::string& dt_cause);

// Throws TimeStepError with timeAdvanceProblem's message when there is one.
void checkTimeAdvances(double time, double dt, double end_time, long long step,
                       long long max_steps, const std::string& dt_cause);

// The message for fluid particle `id` found at `pos` with velocity `vel` outside the domain at
// `step` / `time` (domain.outflow = "stop"): which face it crossed, by how much, and what to
// change (domain.min/max to a suggested value, or domain.outflow = "remove").
std::string domainExitMessage(const SceneConfig& cfg, unsigned id, const double pos[3],
                              const double vel[3], long long step, double time);

}  // namespace sph
