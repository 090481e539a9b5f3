// The fields of an output step file (step_NNNNNN.h5, boundary.h5), listed once. The writer
// (one rank and the collective rows writer), the XDMF attributes and the reader (`sph render`,
// compare) all walk kStepFields, so a field is added, renamed or given units in one place; it
// exists because those four used to spell the list out each, and drifted. The file format is
// fixed by this table: datasets in its order, each followed by its "units/<name>" root attribute.
// The store arrays are named as in ParticleStore::forEachField (the checkpoint's dataset names).
#pragma once

namespace sph {

// Which optional fields the scene's output.fields asks for (position is always written).
struct OutputFields {
  bool velocity = true, density = true, pressure = true, id = true;
};

// The type of a step dataset in the file (little-endian): float32, or int64 for ids (XDMF's
// "Int 8", which ParaView reads; the store holds them as uint32).
enum class StepFieldType { Float32, Int64 };

struct StepField {
  const char* name;              // dataset, XDMF attribute and output.fields name
  int components;                // 3: an n x 3 dataset, an XDMF Vector; 1: n values, a Scalar
  StepFieldType type;
  const char* units;             // the root attribute "units/<name>"
  const char* store[3];          // the ParticleStore arrays of the components (forEachField names)
  bool OutputFields::*enabled;   // the scene's switch; nullptr: always written (and required)
};

inline constexpr StepField kStepFields[] = {
    {"position", 3, StepFieldType::Float32, "m", {"x", "y", "z"}, nullptr},
    {"velocity", 3, StepFieldType::Float32, "m/s", {"vx", "vy", "vz"}, &OutputFields::velocity},
    {"density", 1, StepFieldType::Float32, "kg/m^3", {"rho"}, &OutputFields::density},
    {"pressure", 1, StepFieldType::Float32, "Pa", {"p"}, &OutputFields::pressure},
    {"id", 1, StepFieldType::Int64, "1", {"id"}, &OutputFields::id},
};

// Units of the root attribute "time" ("units/time").
inline constexpr const char* kStepTimeUnits = "s";

inline bool stepFieldEnabled(const StepField& f, const OutputFields& on) {
  return f.enabled == nullptr || on.*f.enabled;
}

}  // namespace sph
