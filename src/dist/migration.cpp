#include "dist/migration.h"

namespace sph {

FieldSet particleFields(const ParticleStore& s, ParticleStore& d) {
  FieldSet f;
  f.add(s.x, d.x).add(s.y, d.y).add(s.z, d.z);
  f.add(s.vx, d.vx).add(s.vy, d.vy).add(s.vz, d.vz);
  f.add(s.rho, d.rho).add(s.p, d.p).add(s.mass, d.mass);
  f.add(s.id, d.id).add(s.kind, d.kind);
  return f;
}

void appendParticles(ParticleStore& a, const ParticleStore& b) {
  auto cat = [](auto& u, const auto& v) { u.insert(u.end(), v.begin(), v.end()); };
  cat(a.x, b.x), cat(a.y, b.y), cat(a.z, b.z);
  cat(a.vx, b.vx), cat(a.vy, b.vy), cat(a.vz, b.vz);
  cat(a.rho, b.rho), cat(a.p, b.p), cat(a.mass, b.mass);
  cat(a.id, b.id), cat(a.kind, b.kind);
}

void Migration::plan(const Decomposition& d, const ParticleStore& s,
                     const std::vector<std::uint32_t>& keys, CommStats* stats) {
  std::vector<std::uint32_t> exp_index;
  std::vector<int> exp_rank;
  m_keep.clear();
  const int me = d.rank();
  for (std::size_t i = 0; i < s.size(); ++i) {
    const int r = d.owner(sortKey(keys[i], s.id[i]));
    if (r == me) {
      m_keep.push_back(std::uint32_t(i));
    } else {
      exp_index.push_back(std::uint32_t(i));
      exp_rank.push_back(r);
    }
  }
  m_plan.build(d.comm(), exp_index, exp_rank, stats);
}

void Migration::apply(ParticleStore& s, std::vector<std::uint32_t>& keys) const {
  ParticleStore imp;
  std::vector<std::uint32_t> imp_keys;
  FieldSet f = particleFields(s, imp);
  f.add(keys, imp_keys);
  m_plan.exchange(f);
  if (m_plan.numExport() > 0) {
    s.permute(m_keep);
    std::vector<std::uint32_t> k(m_keep.size());
    for (std::size_t i = 0; i < m_keep.size(); ++i) k[i] = keys[m_keep[i]];
    keys.swap(k);
  }
  appendParticles(s, imp);
  keys.insert(keys.end(), imp_keys.begin(), imp_keys.end());
}

}  // namespace sph
