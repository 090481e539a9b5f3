// XDMF 3 text for the particle time series. Layout:
//
//   <Domain>
//     <Grid Name="particles" GridType="Collection" CollectionType="Temporal">  (when steps exist)
//       <Grid Name="step_000010" GridType="Collection" CollectionType="Spatial"> <Time/>
//         <Grid Name="fluid" GridType="Uniform"> <Topology/> <Geometry/> <Attribute/>*
//         <Grid Name="boundary" GridType="Uniform">  (the same boundary.h5 in every step)
//       </Grid>
//     </Grid>
//   </Domain>
//
// Every time step is a spatial collection holding both grids because ParaView 5.11's Xdmf3
// readers (Xdmf3ReaderS / Xdmf3ReaderT, what it picks for .xdmf) silently drop a static grid that
// sits beside the temporal collection; the legacy XDMFReader reads either layout. Without steps
// the boundary is a lone uniform grid.
//
// Each grid is a Polyvertex topology (one cell per particle) whose connectivity, geometry and
// attributes are "./<file>:/<dataset>" references into the HDF5 files written by hdf5_writer.cpp.
#include "io/xdmf.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace sph {

namespace {

std::string xmlEscape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

// Times with 17 significant digits so the double round-trips exactly.
std::string formatTime(double t) {
  if (!std::isfinite(t)) throw std::invalid_argument("xdmfSeries: non-finite time value");
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", t);
  return buf;
}

// "./file.h5" unless the name is already relative-with-dot or absolute.
std::string relPath(const std::string& file) {
  if (file.rfind("./", 0) == 0 || file.rfind("../", 0) == 0 || (!file.empty() && file[0] == '/'))
    return file;
  return "./" + file;
}

// Grid name from the file name: "step_000010.h5" -> "step_000010".
std::string stem(const std::string& file) {
  std::string s = file;
  auto slash = s.find_last_of('/');
  if (slash != std::string::npos) s = s.substr(slash + 1);
  auto dot = s.rfind('.');
  if (dot != std::string::npos && dot > 0) s = s.substr(0, dot);
  return s;
}

void dataItem(std::string& out, const std::string& indent, const std::string& dims, bool int64,
              const std::string& file, const std::string& dataset) {
  out += indent + "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" +
         (int64 ? "Int" : "Float") + "\" Precision=\"" + (int64 ? "8" : "4") +
         "\" Format=\"HDF\">" + xmlEscape(relPath(file) + ":/" + dataset) + "</DataItem>\n";
}

void uniformGrid(std::string& out, const std::string& indent, const std::string& name,
                 const XdmfGridEntry& e) {
  const std::string n = std::to_string(e.count);
  const std::string in1 = indent + "  ", in2 = indent + "    ";
  out += indent + "<Grid Name=\"" + xmlEscape(name) + "\" GridType=\"Uniform\">\n";
  out += in1 + "<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n +
         "\" NodesPerElement=\"1\">\n";
  dataItem(out, in2, n, true, e.file, "connectivity");
  out += in1 + "</Topology>\n";
  out += in1 + "<Geometry GeometryType=\"XYZ\">\n";
  dataItem(out, in2, n + " 3", false, e.file, "position");
  out += in1 + "</Geometry>\n";
  for (const auto& a : e.attributes) {
    const bool vec = a.components == 3;
    out += in1 + "<Attribute Name=\"" + xmlEscape(a.name) + "\" AttributeType=\"" +
           (vec ? "Vector" : "Scalar") + "\" Center=\"Node\">\n";
    dataItem(out, in2, vec ? n + " 3" : n, a.int64, e.file, a.name);
    out += in1 + "</Attribute>\n";
  }
  out += indent + "</Grid>\n";
}

}  // namespace

std::string xdmfSeries(const std::vector<XdmfGridEntry>& steps, const XdmfGridEntry* boundary) {
  std::string out;
  out += "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n";
  out += "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  out += "<Xdmf xmlns:xi=\"http://www.w3.org/2001/XInclude\" Version=\"3.0\">\n";
  out += "  <Domain>\n";
  if (!steps.empty()) {
    out += "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (const auto& e : steps) {
      out += "      <Grid Name=\"" + xmlEscape(stem(e.file)) +
             "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n";
      out += "        <Time Value=\"" + formatTime(e.time) + "\"/>\n";
      uniformGrid(out, "        ", "fluid", e);
      if (boundary) uniformGrid(out, "        ", "boundary", *boundary);
      out += "      </Grid>\n";
    }
    out += "    </Grid>\n";
  } else if (boundary) {
    uniformGrid(out, "    ", "boundary", *boundary);
  }
  out += "  </Domain>\n";
  out += "</Xdmf>\n";
  return out;
}

}  // namespace sph
