// Guards: turning a backend's status word into a message that names step, particle and value.
#include <fmt/format.h>

#include "solver/solver.h"

namespace sph {

std::string describeStatus(const StepStatus& st, long long step, double time) {
  std::string what;
  if (st.flags & kStatusNaN) what = "non-finite position, velocity or density";
  else if (st.flags & kStatusEscaped) what = "particle left the domain";
  else if (st.flags & kStatusDensity) what = fmt::format("density {:.6g} kg/m^3 outside the guard band", st.value);
  else if (st.flags & kStatusOverflow) what = "neighbour staging overflow";
  else what = fmt::format("status 0x{:x}", st.flags);
  return fmt::format("numerical trouble at step {} (t = {:.6g} s): {} (particle id {}, sorted "
                     "index {}); see guards.* in the scene",
                     step, time, what, st.particle_id, st.particle_index);
}

}  // namespace sph
