// Structure-of-arrays particle store on the host: the one layout every backend uploads from and
// downloads into. Fluid and boundary particles share the arrays; `kind` tells them apart and
// boundary particles carry their Akinci volume mass psi_b in `mass`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "particle_record.cuh"

namespace sph {

struct ParticleStore {
  std::vector<float> x, y, z;     // position (m)
  std::vector<float> vx, vy, vz;  // velocity (m/s)
  std::vector<float> rho;         // density (kg/m^3)
  std::vector<float> p;           // pressure (Pa)
  std::vector<float> mass;        // kg (fluid) or psi_b (boundary, kg)
  std::vector<uint32_t> id;       // stable particle id, 0..n-1 at creation
  std::vector<uint32_t> kind;     // ParticleKind

  std::size_t size() const { return x.size(); }

  // Every per-particle array once, in a fixed order, with its name (the checkpoint's dataset
  // names): f(name, array). Whatever handles "all fields" (resize, permute, the MPI gather,
  // checkpoints) walks this list; ParticleRecord (kernels/particle_record.cuh) is the same list
  // packed for the wire and the CUDA layout, converted by record() / pushRecord() below.
  static constexpr int kNumFields = 11;
  template <class F>
  void forEachField(F&& f) {
    f("x", x), f("y", y), f("z", z), f("vx", vx), f("vy", vy), f("vz", vz);
    f("rho", rho), f("p", p), f("mass", mass), f("id", id), f("kind", kind);
  }
  template <class F>
  void forEachField(F&& f) const {
    f("x", x), f("y", y), f("z", z), f("vx", vx), f("vy", vy), f("vz", vz);
    f("rho", rho), f("p", p), f("mass", mass), f("id", id), f("kind", kind);
  }

  void resize(std::size_t n) {
    forEachField([n](const char*, auto& v) { v.resize(n, 0); });
  }

  void push(float px, float py, float pz, float pvx, float pvy, float pvz, float m, uint32_t k) {
    x.push_back(px); y.push_back(py); z.push_back(pz);
    vx.push_back(pvx); vy.push_back(pvy); vz.push_back(pvz);
    rho.push_back(0.0f); p.push_back(0.0f); mass.push_back(m);
    id.push_back(static_cast<uint32_t>(id.size()));
    kind.push_back(k);
  }

  // Applies a gather permutation: new[i] = old[perm[i]] for every array.
  void permute(const std::vector<uint32_t>& perm);

  // The wire record of particle i (kernels/particle_record.cuh: the one list of particle fields
  // that migration, the halo and the CUDA layout share), and its inverse.
  ParticleRecord record(std::size_t i, uint32_t aux = 0) const {
    return ParticleRecord{x[i], y[i], z[i], mass[i], vx[i], vy[i], vz[i], kind[i], rho[i], p[i],
                          id[i], aux};
  }
  void pushRecord(const ParticleRecord& r, uint32_t kind_or = 0) {
    x.push_back(r.x); y.push_back(r.y); z.push_back(r.z);
    vx.push_back(r.vx); vy.push_back(r.vy); vz.push_back(r.vz);
    rho.push_back(r.rho); p.push_back(r.p); mass.push_back(r.mass);
    id.push_back(r.id);
    kind.push_back(r.kind | kind_or);
  }

  std::size_t countKind(uint32_t k) const {
    std::size_t c = 0;
    for (auto v : kind) c += (v == k);
    return c;
  }
};

}  // namespace sph
