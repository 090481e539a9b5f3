#include "app/run_control.h"

#include <signal.h>

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>

#include "core/config.h"

namespace sph::app {

namespace fs = std::filesystem;

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void onStopSignal(int sig) { g_stop_signal = sig; }

// step_NNNNNN.h5 -> NNNNNN (-1 for other names).
long long stepFileNumber(const fs::path& p) {
  const std::string n = p.filename().string();
  long long step = -1;
  char tail = 0;
  if (n.rfind("step_", 0) != 0 || p.extension() != ".h5" ||
      std::sscanf(n.c_str(), "step_%lld.h5%c", &step, &tail) != 1)
    return -1;
  return step;
}

}  // namespace

void installStopHandlers() {
  // The signal is never cleared: main() installs the handlers before anything else, so that a
  // signal during start-up (MPI, the scene, a restart's read; Slurm's --signal can come seconds
  // into a segment) stops the run at its first step instead of killing the process.
  struct sigaction sa {};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGUSR1, &sa, nullptr);
  // Ctrl-C: the same orderly stop (checkpoint, diagnostics, exit 0) instead of losing the run;
  // a second Ctrl-C ends it at once (SA_RESETHAND: the previous checkpoint stays intact).
  // Installed even where the shell started us with SIGINT ignored (a background job), so that
  // `kill -INT` behaves as a Ctrl-C does.
  sa.sa_flags = SA_RESTART | SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
}

int stopSignal() { return g_stop_signal; }

std::string restartSceneHash(SceneConfig cfg) {
  const SceneConfig defaults;
  cfg.end_time = defaults.end_time;
  cfg.max_steps = defaults.max_steps;
  cfg.checkpoint_interval_steps = defaults.checkpoint_interval_steps;
  cfg.checkpoint_keep = defaults.checkpoint_keep;
  cfg.checkpoint_wall_limit = defaults.checkpoint_wall_limit;
  // Catalyst pipelines only look at the state: a restart may add, change or drop them.
  cfg.has_catalyst = defaults.has_catalyst;
  cfg.catalyst_scripts = defaults.catalyst_scripts;
  cfg.catalyst_interval = defaults.catalyst_interval;
  // Keys newer than checkpoint format 4 count only where a scene uses them: a format-4
  // checkpoint of the same scene still restarts.
  return hashText(resolvedSceneToml(cfg, true));
}

bool loadRestartCheckpoint(const std::string& out, const std::string& restart,
                           const std::string& scene_path, const std::string& hash,
                           CheckpointState* ckpt, std::string* ckpt_path, std::string* error) {
  std::error_code ec;
  if (!fs::is_directory(out, ec)) {
    *error = fmt::format("--restart: output folder '{}' does not exist (pass the --out of the "
                         "run to continue)",
                         out);
    return false;
  }
  *ckpt_path = restart == "latest" ? latestCheckpoint(out) : restart;
  if (ckpt_path->empty()) {
    *error = fmt::format("--restart latest: no checkpoint_*.h5 in '{}'", out);
    return false;
  }
  try {
    *ckpt = readCheckpoint(*ckpt_path);
  } catch (const std::exception& e) {
    *error = fmt::format("--restart: cannot use checkpoint '{}': {}", *ckpt_path, e.what());
    return false;
  }
  if (ckpt->scene_hash != hash) {
    *error = fmt::format(
        "--restart: checkpoint '{}' was written for a different scene (scene hash {}) than "
        "'{}' with the given --set overrides (scene hash {}); only time.end, time.max_steps and "
        "checkpoint.* may change on a restart",
        *ckpt_path, ckpt->scene_hash, scene_path, hash);
    return false;
  }
  return true;
}

void removeStepFilesAfter(const std::string& out, long long step) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out, ec))
    if (stepFileNumber(e.path()) > step) fs::remove(e.path(), ec);
}

std::string stopReason(int sig, double wall_limit) {
  if (sig == SIGTERM) return "received SIGTERM";
  if (sig == SIGUSR1) return "received SIGUSR1";
  if (sig == SIGINT) return "received SIGINT (Ctrl-C)";
  return fmt::format("wall-time limit of {} s reached", wall_limit);
}

}  // namespace sph::app
