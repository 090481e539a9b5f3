// XDMF (v3) text for a temporal collection of Polyvertex particle grids, each pointing at the
// datasets of one HDF5 step file with a "./file.h5:/dataset" relative path.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace sph {

struct XdmfGridEntry {
  double time;
  std::string file;  // file name relative to the XDMF file
  std::size_t count;
  std::vector<std::string> scalar_fields;  // e.g. density, pressure, id
  std::vector<std::string> vector_fields;  // e.g. velocity
};

std::string xdmfSeries(const std::vector<XdmfGridEntry>& steps, const XdmfGridEntry* boundary);

}  // namespace sph
