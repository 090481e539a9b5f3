#include <hdf5.h>

#include <fmt/format.h>

#include "io/hdf5_writer.h"

namespace sph {

std::string hdf5Description() {
  unsigned maj = 0, min = 0, rel = 0;
  H5get_libversion(&maj, &min, &rel);
#ifdef H5_HAVE_PARALLEL
  const char* par = "parallel";
#else
  const char* par = "serial";
#endif
  return fmt::format("{}.{}.{} ({})", maj, min, rel, par);
}

}  // namespace sph
