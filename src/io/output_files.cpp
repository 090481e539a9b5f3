#include "io/output_files.h"

#include <hdf5.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "io/h5_util.h"

namespace sph {

namespace fs = std::filesystem;

namespace {

bool startsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// The first `n` bytes of a file ("" when unreadable).
std::string head(const std::string& path, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), std::streamsize(n));
  s.resize(std::size_t(in.gcount()));
  return s;
}

bool hasRootAttributes(const std::string& path, std::initializer_list<const char*> names) {
  h5::ErrorSilencer quiet;
  const htri_t is_h5 = H5Fis_hdf5(path.c_str());
  if (is_h5 <= 0) return false;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return false;
  bool all = true;
  for (const char* n : names) all = all && H5Aexists(f, n) > 0;
  H5Fclose(f);
  return all;
}

}  // namespace

std::string outputMarkerText() {
  return "sph output folder: sph run --overwrite replaces only the files sph wrote here\n";
}

bool isOutputFileName(const std::string& n) {
  const fs::path p(n);
  return ((startsWith(n, "step_") || startsWith(n, "checkpoint_")) && p.extension() == ".h5") ||
         n == "series.xdmf" || n == "boundary.h5" || n == "scene.toml" || n == "run.log" ||
         n == "probes.csv" || n == "diagnostics.json";
}

bool isSphHdf5File(const std::string& path) {
  // Checkpoints: the checksum trailer at the end, then the format attribute.
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (!ec && size >= 24) {
    std::ifstream in(path, std::ios::binary);
    in.seekg(std::streamoff(size - 24));
    char magic[8] = {};
    in.read(magic, 8);
    if (in && std::memcmp(magic, "SPHCKSUM", 8) == 0) return hasRootAttributes(path, {"format"});
  }
  return hasRootAttributes(path, {"scene_hash", "git_hash"});
}

std::string notOurFileReason(const std::string& path, bool marker) {
  const std::string n = fs::path(path).filename().string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return "it is not a regular file";
  if (fs::path(n).extension() == ".h5")
    return isSphHdf5File(path) ? "" : "it is not an HDF5 file written by sph";
  if (!marker)
    return std::string("the folder holds no ") + kOutputMarker +
           " marker, so no sph run prepared it";
  const std::string h = head(path, 512);
  bool ok = false;
  if (n == "scene.toml") ok = startsWith(h, "# Resolved sph scene:");
  else if (n == "series.xdmf") ok = startsWith(h, "<?xml") && h.find("<Xdmf") != std::string::npos;
  else if (n == "diagnostics.json") ok = startsWith(h, "{\n  \"outcome\":");
  else if (n == "probes.csv") ok = startsWith(h, "# sph probes of scene");
  else if (n == "run.log") ok = true;  // no content of its own: the marker decides
  return ok ? "" : "its content is not what sph writes there";
}

}  // namespace sph
