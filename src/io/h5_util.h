// Internal helpers shared by the HDF5 writers of src/io (step files, checkpoints): checked HDF5
// calls whose errors carry the innermost HDF5 message, an RAII handle, a silencer for HDF5's
// automatic error printing, and the POSIX steps of crash-safe writing (fsync, rename, directory
// fsync). Not part of the public interface: include only from src/io/*.cpp.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>
#include <utility>

namespace sph::h5 {

// The HDF5 types of a C++ element type: file() the little-endian type stored in the file, mem()
// the native type in memory, cls the type class a reader expects. Arrays are written and read
// through these (checkpoint fields through ParticleStore::forEachField), so the type of a dataset
// follows from the vector it comes from; a type without a specialisation does not compile.
template <class T>
struct Type;
template <>
struct Type<float> {
  static hid_t file() { return H5T_IEEE_F32LE; }
  static hid_t mem() { return H5T_NATIVE_FLOAT; }
  static constexpr H5T_class_t cls = H5T_FLOAT;
};
template <>
struct Type<uint8_t> {
  static hid_t file() { return H5T_STD_U8LE; }
  static hid_t mem() { return H5T_NATIVE_UINT8; }
  static constexpr H5T_class_t cls = H5T_INTEGER;
};
template <>
struct Type<uint32_t> {
  static hid_t file() { return H5T_STD_U32LE; }
  static hid_t mem() { return H5T_NATIVE_UINT32; }
  static constexpr H5T_class_t cls = H5T_INTEGER;
};
template <>
struct Type<int64_t> {
  static hid_t file() { return H5T_STD_I64LE; }
  static hid_t mem() { return H5T_NATIVE_INT64; }
  static constexpr H5T_class_t cls = H5T_INTEGER;
};

// Turns off HDF5's automatic error-stack printing for its lifetime (restores the old handler).
class ErrorSilencer {
 public:
  ErrorSilencer();
  ~ErrorSilencer();
  ErrorSilencer(const ErrorSilencer&) = delete;
  ErrorSilencer& operator=(const ErrorSilencer&) = delete;

 private:
  H5E_auto2_t m_func = nullptr;
  void* m_data = nullptr;
  bool m_saved = false;
};

// The current HDF5 error stack as one line (API call and innermost cause); clears the stack.
std::string takeHdf5Error();

// Throws std::runtime_error("HDF5 error in '<file>': <what> [<hdf5 stack>]").
[[noreturn]] void fail(const std::string& file, const std::string& what);
hid_t check(hid_t id, const std::string& file, const std::string& what);
void check(herr_t r, const std::string& file, const std::string& what);

// Owns one HDF5 identifier.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : m_id(id), m_close(closer) {}
  Handle(Handle&& o) noexcept : m_id(std::exchange(o.m_id, H5I_INVALID_HID)), m_close(o.m_close) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      m_id = std::exchange(o.m_id, H5I_INVALID_HID);
      m_close = o.m_close;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  hid_t get() const { return m_id; }
  // Closes now and reports the result (for the checked close of files and datasets).
  herr_t close() {
    herr_t r = 0;
    if (m_id >= 0 && m_close) r = m_close(m_id);
    m_id = H5I_INVALID_HID;
    return r;
  }

 private:
  void reset();
  hid_t m_id = H5I_INVALID_HID;
  Closer m_close = nullptr;
};

// sec2 (POSIX) driver; STRONG close so H5Fclose really flushes and closes everything; best-effort
// file locking (don't fail on file systems without flock, e.g. some NFS mounts).
Handle makeFapl(const std::string& file);

// ---- POSIX helpers ----
std::string joinPath(const std::string& dir, const std::string& name);
bool isDirectory(const std::string& path);
// fsync of a file; throws naming the file on failure.
void syncFile(const std::string& path);
// Makes a rename durable; failures are ignored (not every file system supports it).
void syncDirectory(const std::string& dir);
// rename(tmp, path); on failure removes tmp and throws naming both.
void renameInto(const std::string& tmp, const std::string& path);

}  // namespace sph::h5
