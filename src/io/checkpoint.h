// Restart checkpoints: the complete particle state of a run (every array, native precision, the
// backend's current sorted order) plus the time-stepping and output counters and the resolved
// scene (a dataset: format 4), and the emitter state and removed count of open scenes (format 5),
// in one HDF5 file. Format 4 files are read too (as a state with nothing emitted or removed);
// other versions are refused, naming theirs. The particle arrays are the datasets /x, /y, ..., /kind: one per field of
// ParticleStore::forEachField, named and ordered as there, so a field added to the store is
// checkpointed without a change here. Each dataset carries a 64-bit FNV-1a checksum of its raw bytes, and
// the root attributes (counters, times, scene text and hash) one more; readCheckpoint verifies
// them all, so a damaged checkpoint is refused instead of silently resumed.
// Files are written to "<path>.tmp", fsync'ed, renamed into place and the folder fsync'ed: a
// crash leaves either the previous checkpoint or the new one, never a half-written file.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/particle_store.h"

namespace sph {

struct CheckpointState {
  ParticleStore particles;   // sorted order, fluid and boundary (masses included)
  double time = 0, dt = 0;   // simulated time (s), last time step (s)
  double dt_limit = 0;       // PCISPH adaptive time-step limit for the next step (s; 0 = none)
  long long step = 0;        // steps done
  long long outputs = 0;     // output steps written so far
  double next_output = 0;    // simulated time of the next output step (s)
  std::string scene_toml;    // the resolved scene of the run (at most kMaxCheckpointSceneBytes)
  std::string scene_hash;    // hash identifying the scene (see cmd_run.cpp)
  // Kinetic and potential energy (J) of the run's step 0 (restarts included), so that a restart
  // reports the energy drift over the whole run; NaN where unknown.
  double start_kinetic = std::numeric_limits<double>::quiet_NaN();
  double start_potential = std::numeric_limits<double>::quiet_NaN();
  // Open scenes (format 5): layers emitted per [[emitter]], the id of the next emitted particle
  // (-1: after the largest id in `particles`), particles emitted and fluid removed (domain.outflow)
  // so far. A format 4 checkpoint (no emitters existed) reads as empty / -1 / 0 / 0.
  std::vector<int64_t> emitter_layers;
  int64_t next_id = -1;
  int64_t emitted = 0, removed = 0;
};

// The largest scene text a checkpoint stores (a dataset since format 4; far above the scene
// file limit of core/config.h, whose resolved text with comments is a few times the file).
constexpr std::size_t kMaxCheckpointSceneBytes = std::size_t(256) << 20;

// 64-bit FNV-1a of raw bytes.
uint64_t fnv1a64(const void* data, std::size_t bytes);

// version: the format to write, 0 = the current one; 4 writes the previous format (no emitter
// state; refused when `state` has emitted or removed anything), for tests of the reader.
void writeCheckpoint(const std::string& path, const CheckpointState& state, int version = 0);
// Throws std::runtime_error naming the file (and the dataset, where one is concerned) when the
// file is missing, truncated, not HDF5, or a dataset has the wrong shape or checksum.
CheckpointState readCheckpoint(const std::string& path);
// The file's bytes: the trailer (size, whole-file checksum) first, then readCheckpointImage on
// the HDF5 part. This is what readCheckpoint runs; fuzz_checkpoint fuzzes it.
CheckpointState readCheckpointBytes(const void* data, std::size_t size, const std::string& label);
// The HDF5 part alone (no trailer) as an in-memory file image: format, version, shapes and the
// per-dataset and attribute checksums. HDF5 parses these bytes unprotected (fuzz_checkpoint_image).
CheckpointState readCheckpointImage(const void* data, std::size_t size, const std::string& label);

// "checkpoint_00000042.h5" for step 42.
std::string checkpointName(long long step);
// Path of the checkpoint with the highest step in dir ("" when there is none).
std::string latestCheckpoint(const std::string& dir);
// Steps of the checkpoints in dir, ascending.
std::vector<long long> listCheckpoints(const std::string& dir);
// Removes all but the `keep` highest-step checkpoints in dir.
void pruneCheckpoints(const std::string& dir, int keep);

}  // namespace sph
