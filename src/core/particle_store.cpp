#include "core/particle_store.h"

namespace sph {

namespace {
template <class T>
void gather(std::vector<T>& v, const std::vector<uint32_t>& perm) {
  std::vector<T> out(perm.size());
  for (std::size_t i = 0; i < perm.size(); ++i) out[i] = v[perm[i]];
  v.swap(out);
}
}  // namespace

void ParticleStore::permute(const std::vector<uint32_t>& perm) {
  forEachField([&](const char*, auto& v) { gather(v, perm); });
}

static_assert(ParticleStore::kNumFields + 1 == kRecordWords,
              "a ParticleRecord packs every field of the store (plus aux)");

}  // namespace sph
