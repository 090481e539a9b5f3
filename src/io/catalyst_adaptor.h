// ParaView Catalyst in situ (legacy Catalyst API of ParaView 5.11: vtkCPProcessor and the
// Python pipelines, README "In situ with ParaView Catalyst"). Every catalyst.interval steps
// each rank hands its owned particles to the scripts of catalyst.scripts as one vtkPolyData
// piece (a vertex cell per particle; point arrays velocity, density, pressure, id, kind,
// surface) on the channel "input", with the simulation time and step. The scripts run on every
// rank together (ParaView's own MPI parallelism), so every call is collective.
//
// VTK and ParaView live in a plugin, libsph_catalyst.so (catalyst_plugin.h says why), loaded at
// the first use; builds without Catalyst (SPH_ENABLE_CATALYST=OFF, or AUTO without paraview-dev)
// have none, and available() says so. The processor is finalised in the destructor, which must
// run before MPI_Finalize (after MPI_Finalize the program exits 1).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/particle_store.h"

namespace sph {

// A failure of the Catalyst pipeline (a script that does not load or raises). Thrown on every
// rank alike (the outcome is all-reduced), so no rank is left waiting in a collective.
class CatalystError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Seconds spent per part over the calls so far (this rank's). The first call, where the scripts
// build their pipelines and views, is counted apart from the others.
struct CatalystTotals {
  long long calls = 0;
  double first_s = 0;      // the whole first call
  double convert_s = 0;    // later calls: the particles into a vtkPolyData
  double coprocess_s = 0;  // later calls: RequestDataDescription + CoProcess, the scripts' work
};

class CatalystAdaptor {
 public:
  // True when this build has the adaptor and its plugin loads (loading it takes ParaView's
  // libraries in: call only for scenes that use Catalyst); why not, for messages.
  static bool available();
  static std::string unavailableReason();
  // "ParaView 5.11.0 (legacy Catalyst API, ...)", or "not available: <why>", for sph info.
  static std::string description();

  // Collective over comm. Loads every script (version-2 scripts, `# script-version: 2` as
  // their first line, or version-1 coprocessing scripts); files the scripts write go
  // relative to working_dir (created by rank 0). Throws CatalystError on every rank when a
  // script does not load, naming it.
  CatalystAdaptor(const std::vector<std::string>& scripts, MPI_Comm comm,
                  const std::string& working_dir);
  ~CatalystAdaptor();
  CatalystAdaptor(const CatalystAdaptor&) = delete;
  CatalystAdaptor& operator=(const CatalystAdaptor&) = delete;

  // Collective: hands this rank's owned particles (no ghosts) to the pipelines. surface: one
  // flag per particle of `owned` (1 = free-surface fluid particle), or empty for none known.
  // Throws CatalystError on every rank when a pipeline fails on any rank.
  void coprocess(long long step, double time, const ParticleStore& owned,
                 const std::vector<std::uint8_t>& surface);

  const CatalystTotals& totals() const { return m_totals; }

 private:
  MPI_Comm m_comm;
  void* m_handle = nullptr;  // the plugin's processor
  std::string m_scripts;     // for messages
  CatalystTotals m_totals;
};

}  // namespace sph
