// Built when ParaView Catalyst is not compiled in (SPH_ENABLE_CATALYST=OFF, or AUTO without
// paraview-dev): the adaptor reports why, and sph run refuses a scene with [catalyst].
#include "io/catalyst_adaptor.h"

namespace sph {

struct CatalystAdaptor::Impl {};

bool CatalystAdaptor::available() { return false; }

std::string CatalystAdaptor::unavailableReason() {
  return "this build has no ParaView Catalyst adaptor (configured with SPH_ENABLE_CATALYST=OFF, "
         "or AUTO without ParaView's development files: jobs/setup.sh --catalyst, then "
         "reconfigure with -DSPH_ENABLE_CATALYST=ON)";
}

std::string CatalystAdaptor::description() { return "not built"; }

CatalystAdaptor::CatalystAdaptor(const std::vector<std::string>&, MPI_Comm, const std::string&) {
  throw CatalystError(unavailableReason());
}

CatalystAdaptor::~CatalystAdaptor() = default;

void CatalystAdaptor::coprocess(long long, double, const ParticleStore&,
                                const std::vector<std::uint8_t>&) {
  throw CatalystError(unavailableReason());
}

}  // namespace sph
