// Launcher of the probe sample on the device (math: probes.cuh; the host side:
// src/backend/cuda/cuda_probes.cpp). One pass, one thread per particle: the surge front, the
// density statistics and the counts need every fluid particle anyway, so the point probes and
// gauges ride along with a box test per probe (a few compares per particle) instead of a
// neighbour-block search of their own.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "probes.cuh"
#include "sort_keys.cuh"

namespace sph {

// Over particles [0, n) with kind == kFluid, adds into words (zeroed by the caller,
// probeWordSum(P) + kWordTail of them): the maxima as ordered bits (atomicMax), the gauges'
// fixed-point fractions and the deviation sum (64-bit integer atomics: the same sums in any
// order), the fluid counts, and in words[probeWordSum(P) + kWordRows] the number of point-probe
// terms; the first row_cap of them are written to rows (in no fixed order: the host sorts them
// by id). More terms than row_cap: run again with more rows.
void launchProbeSample(const DeviceParticles& d, uint32_t n, const ProbeParams& P,
                       const ProbeGroup* groups, const ProbePoint* points, const ProbeGauge* gauges,
                       unsigned long long* words, ProbeRow* rows, uint32_t row_cap,
                       cudaStream_t stream);

}  // namespace sph
