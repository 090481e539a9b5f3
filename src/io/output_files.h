// Which files in an output folder are sph's own, for `sph run --overwrite`, which must never
// replace a file it did not write (a user's scene.toml in `--out .`, say).
//
// How a file is told to be ours: by its name (the names a run writes) and by its content. HDF5
// files carry strong signatures: a checkpoint ends with the "SPHCKSUM" trailer and has the root
// attribute format = "sph-checkpoint"; step and boundary files have the root attributes
// "scene_hash" and "git_hash". Text files (scene.toml, series.xdmf, diagnostics.json, probes.csv,
// run.log) carry weak ones (a resolved scene.toml starts with a fixed comment line that a user's
// copy keeps), so they count as ours only in a folder that also holds the marker file
// ".sph-output", which `sph run` writes into every output folder it prepares: a user's own
// scene.toml in a folder that no run prepared (`--out .`) is never ours, however it looks.
// What remains possible: a resolved scene.toml copied by hand into a folder that a run prepared
// is taken for the run's own.
#pragma once

#include <string>

namespace sph {

// The marker file `sph run` writes into an output folder it prepares.
constexpr const char* kOutputMarker = ".sph-output";
// Its content (one line).
std::string outputMarkerText();

// A file name that a run writes into its output folder (step_*.h5, checkpoint_*.h5, boundary.h5,
// series.xdmf, scene.toml, diagnostics.json, probes.csv, run.log).
bool isOutputFileName(const std::string& name);

// "" when `path` (a file named as isOutputFileName says) is ours by the rules above, given
// whether its folder holds the marker; else why it is not (for the error message).
std::string notOurFileReason(const std::string& path, bool folder_has_marker);

// True when `path` is an HDF5 file that sph wrote: a checkpoint or a step / boundary file.
bool isSphHdf5File(const std::string& path);

}  // namespace sph
