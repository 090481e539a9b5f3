// One particle packed for the wire: migration and ghost import move these records (48 bytes,
// the device layout of cuda_backend.cpp plus one spare word), and the host store converts to and
// from them with the same two functions, so the list of particle fields exists once here.
// `aux` carries the destination rank of a migrant; it is not a particle field.
#pragma once

#include "common.cuh"

namespace sph {

struct ParticleRecord {
  float x, y, z, mass;      // = pos float4
  float vx, vy, vz;         // = vel float4 ...
  uint32_t kind;            // ... with the kind bits in .w
  float rho, p;             // = rhop float2
  uint32_t id;
  uint32_t aux;
};
static_assert(sizeof(ParticleRecord) == 48, "records are 12 words");
constexpr int kRecordWords = 12;  // the 11 fields of ParticleStore::forEachField + aux

// Bytes one particle puts on the wire in each part of the exchange (for the PCIe/MPI counts).
constexpr int kMigrantBytes = int(sizeof(ParticleRecord));
constexpr int kGhostBytes = int(sizeof(ParticleRecord));
constexpr int kRefreshRhoPBytes = 8;       // rho, p
constexpr int kRefreshPredictedBytes = 16;  // PCISPH x* (x, y, z, mass)

}  // namespace sph
