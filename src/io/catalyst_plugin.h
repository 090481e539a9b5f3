// The C interface between sph and its Catalyst plugin (libsph_catalyst.so, catalyst_vtk.cpp),
// which sph loads with dlopen only when a scene has [catalyst]. ParaView's libraries (about 370
// of them) are then loaded only by runs that use them: linked into sph they added half a second
// to every start, before main() can install its signal handlers, and a binary copied to a
// machine without ParaView would not start at all. Plain C types only, and nothing thrown
// across: the plugin reports 0 / 1 and ParaView prints its own (Python) errors.
#pragma once

#include <mpi.h>

#include <cstddef>
#include <cstdint>

extern "C" {

// One rank's owned particles for one call (arrays of n, borrowed for the call).
struct SphCatalystParticles {
  std::size_t n;
  const float *x, *y, *z, *vx, *vy, *vz, *rho, *p;
  const std::uint32_t *id, *kind;
  const std::uint8_t* surface;  // nullptr: no surface flags
};

// The ParaView version the plugin was built against, e.g. "5.11.0".
typedef const char* (*SphCatalystVersionFn)();
// Collective over comm: a vtkCPProcessor whose output files go relative to working_dir.
// Returns a handle, or nullptr when the processor does not initialise.
typedef void* (*SphCatalystCreateFn)(MPI_Comm comm, const char* working_dir);
// Adds a pipeline script (version 2 when its first line says `# script-version: 2`, else
// version 1); 1 when it compiled and ParaView loaded it, else 0.
typedef int (*SphCatalystAddScriptFn)(void* handle, const char* path);
// Hands the particles to the pipelines at (step, time); 1 on success. *convert_s: seconds spent
// building the vtkPolyData (0 when no pipeline wanted this step).
typedef int (*SphCatalystCoprocessFn)(void* handle, long long step, double time,
                                      const SphCatalystParticles* particles, double* convert_s);
// Finalises the processor (before MPI_Finalize) and frees the handle.
typedef void (*SphCatalystDestroyFn)(void* handle);

}  // extern "C"

// The symbol names, shared by the plugin and the loader.
#define SPH_CATALYST_VERSION_SYMBOL "sphCatalystVersion"
#define SPH_CATALYST_CREATE_SYMBOL "sphCatalystCreate"
#define SPH_CATALYST_ADD_SCRIPT_SYMBOL "sphCatalystAddScript"
#define SPH_CATALYST_COPROCESS_SYMBOL "sphCatalystCoprocess"
#define SPH_CATALYST_DESTROY_SYMBOL "sphCatalystDestroy"
