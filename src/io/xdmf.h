// XDMF (v3) text for a temporal collection of spatial collections, one per output step, each
// holding the step's fluid grid and the static boundary grid (Polyvertex particle grids pointing
// at the datasets of the HDF5 files with "./file.h5:/dataset" relative paths; layout in xdmf.cpp).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace sph {

// One <Attribute> of a grid: the dataset of that name, n x 3 (an XDMF Vector) or n values (a
// Scalar), float32 or int64 (the writer builds these from kStepFields, io/step_fields.h).
struct XdmfAttribute {
  std::string name;
  int components;  // 3 or 1
  bool int64;
};

struct XdmfGridEntry {
  double time;
  std::string file;  // file name relative to the XDMF file
  std::size_t count;
  std::vector<XdmfAttribute> attributes;  // in this order, after the geometry (/position)
};

std::string xdmfSeries(const std::vector<XdmfGridEntry>& steps, const XdmfGridEntry* boundary);

}  // namespace sph
