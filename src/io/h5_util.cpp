// Shared HDF5 and POSIX helpers of src/io (see h5_util.h).
#include "io/h5_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace sph::h5 {

// ---- HDF5 error handling -----------------------------------------------------------------------

ErrorSilencer::ErrorSilencer() {
  m_saved = H5Eget_auto2(H5E_DEFAULT, &m_func, &m_data) >= 0;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

ErrorSilencer::~ErrorSilencer() {
  if (m_saved) H5Eset_auto2(H5E_DEFAULT, m_func, m_data);
}

namespace {

struct ErrorWalk {
  std::string api, inner;
};

herr_t walkError(unsigned n, const H5E_error2_t* e, void* data) {
  auto* w = static_cast<ErrorWalk*>(data);
  std::string msg = std::string(e->func_name ? e->func_name : "?") + ": " +
                    (e->desc && *e->desc ? e->desc : "(no description)");
  if (n == 0) w->api = msg;
  w->inner = std::move(msg);
  return 0;
}

}  // namespace

std::string takeHdf5Error() {
  ErrorWalk w;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, walkError, &w);
  H5Eclear2(H5E_DEFAULT);
  if (w.api.empty()) return "";
  if (w.inner == w.api) return " [" + w.api + "]";
  return " [" + w.api + " <- " + w.inner + "]";
}

void fail(const std::string& file, const std::string& what) {
  throw std::runtime_error("HDF5 error in '" + file + "': " + what + takeHdf5Error());
}

hid_t check(hid_t id, const std::string& file, const std::string& what) {
  if (id < 0) fail(file, what);
  return id;
}

void check(herr_t r, const std::string& file, const std::string& what) {
  if (r < 0) fail(file, what);
}

void Handle::reset() {
  if (m_id >= 0 && m_close && H5Iis_valid(m_id) > 0) {
    ErrorSilencer quiet;
    m_close(m_id);
    H5Eclear2(H5E_DEFAULT);
  }
  m_id = H5I_INVALID_HID;
}

Handle makeFapl(const std::string& file) {
  Handle fapl(check(H5Pcreate(H5P_FILE_ACCESS), file, "cannot create file access property list"),
              H5Pclose);
  check(H5Pset_fapl_sec2(fapl.get()), file, "cannot select the sec2 file driver");
  check(H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG), file, "cannot set the close degree");
#if H5_VERSION_GE(1, 10, 7)
  check(H5Pset_file_locking(fapl.get(), true, true), file, "cannot set file locking");
#endif
  return fapl;
}

// ---- POSIX helpers -----------------------------------------------------------------------------

std::string joinPath(const std::string& dir, const std::string& name) {
  if (dir.empty()) return name;
  if (dir.back() == '/') return dir + name;
  return dir + "/" + name;
}

bool isDirectory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

void syncFile(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    int err = errno;
    if (fd >= 0) ::close(fd);
    throw std::runtime_error("cannot sync '" + path + "': " + std::strerror(err));
  }
  ::close(fd);
}

void syncDirectory(const std::string& dir) {
  int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

void renameInto(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    int err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(err));
  }
}

}  // namespace sph::h5
