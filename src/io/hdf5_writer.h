// HDF5 output: one file per output step plus an XDMF time series (xdmf.h) that ParaView opens
// as one dataset. Particles are written ordered by id, so files from different runs (and, later,
// different rank counts) compare directly.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "core/particle_store.h"
#include "io/step_fields.h"

namespace sph {

// Root attributes of every particle file. The fields, their units and OutputFields (which of
// them a scene writes) are the table of io/step_fields.h.
struct RunMetadata {
  std::string version, git_hash, scene_hash, scene_name, backend;
};

class OutputWriter {
 public:
  // dir must exist. Writes <dir>/series.xdmf and <dir>/step_NNNNNN.h5 files.
  OutputWriter(std::string dir, RunMetadata meta, OutputFields fields);
  // Writes the fluid particles (kind == kFluid) of s, ordered by id; returns the file path.
  // Each file is written to a temporary name and renamed when complete, and the XDMF series
  // is rewritten (also atomically) to include it.
  std::string writeStep(long long step, double time, const ParticleStore& s);
  // Collective over comm (parallel HDF5 builds): every rank passes its own particles (no ghosts);
  // each writes its fluid particles into their rows (row = id) with collective MPI-IO, and rank 0
  // renames the file and rewrites the XDMF. The result is the file writeStep would write from the
  // gathered particles. Every rank needs an OutputWriter on the same folder.
  std::string writeStepCollective(MPI_Comm comm, long long step, double time,
                                  const ParticleStore& owned);
  static bool parallelAvailable();
  // Writes the static boundary particles once (<dir>/boundary.h5); included in the XDMF.
  std::string writeBoundary(const ParticleStore& s);
  // Restart: learns the step files already in the folder (step_NNNNNN.h5 with step <= max_step,
  // reading their time and particle count) and boundary.h5, so that later writeStep calls extend
  // the same XDMF series; rewrites the XDMF. Files of later steps are left alone and not listed.
  void adoptExisting(long long max_step);
  const std::string& dir() const { return m_dir; }
  // Number of step files in the series (written or adopted).
  std::size_t stepFiles() const { return m_entries.size(); }

 private:
  struct Entry {
    long long step;
    double time;
    std::string file;
    std::size_t count;
  };
  std::string m_dir;
  RunMetadata m_meta;
  OutputFields m_fields;
  std::vector<Entry> m_entries;
  std::string m_boundary_file;
  std::size_t m_boundary_count = 0;
  void writeXdmf() const;
  void addEntry(const Entry& e);  // add or replace the step's entry, kept in step order
};

// Reads a step file back (for tests and `sph render`): fills the store arrays of every field of
// kStepFields the file holds (position required); ids default to 0..n-1, kinds to fluid.
ParticleStore readStep(const std::string& path, double* time = nullptr, long long* step = nullptr);
// "1.10.8 (parallel)": the HDF5 library this build links.
std::string hdf5Description();

// Reads a string attribute of the root group ("" when absent).
std::string readAttribute(const std::string& path, const std::string& name);

}  // namespace sph
