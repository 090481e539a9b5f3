// What `sph run` shares between the one-rank and the MPI drivers for stopping and restarting:
// the stop signals (SIGTERM / SIGUSR1 / SIGINT), the scene hash a checkpoint is matched against,
// and the checks a checkpoint passes before a restart writes anything.
#pragma once

#include <csignal>
#include <string>

#include "core/scene_config.h"
#include "io/checkpoint.h"

namespace sph::app {

// Installs SIGTERM / SIGUSR1 / SIGINT handlers that only record the signal; stopSignal()
// returns it (0 when none came since the process started). main() installs them first; the
// step loops poll it after every step.
void installStopHandlers();
int stopSignal();

// The hash a checkpoint is matched against: the resolved scene without the keys that only say
// how long to run and how to checkpoint (time.end, time.max_steps, checkpoint.*) and of the
// Catalyst pipelines ([catalyst]), which a restart may change.
std::string restartSceneHash(SceneConfig cfg);

// "--restart latest|FILE" for the output folder `out`: finds the checkpoint, reads and verifies
// it (checksums) and checks its scene hash against `hash`. On failure returns false with the
// message (naming the folder / file / hash) in *error; nothing is written either way.
bool loadRestartCheckpoint(const std::string& out, const std::string& restart,
                           const std::string& scene_path, const std::string& hash,
                           CheckpointState* ckpt, std::string* ckpt_path, std::string* error);

// Removes the step files of steps after `step` (an interrupted continuation's; superseded).
void removeStepFilesAfter(const std::string& out, long long step);

// "received SIGTERM" / "received SIGUSR1" / "received SIGINT (Ctrl-C)" / "wall-time limit of N s
// reached".
std::string stopReason(int sig, double wall_limit);

}  // namespace sph::app
