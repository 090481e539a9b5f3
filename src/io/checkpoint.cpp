// Restart checkpoints (see checkpoint.h), HDF5 C API through the shared helpers of h5_util.h.
#include "io/checkpoint.h"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "io/h5_util.h"

namespace sph {

namespace {

using h5::check;
using h5::ErrorSilencer;
using h5::fail;
using h5::Handle;

namespace fs = std::filesystem;

constexpr const char* kFormat = "sph-checkpoint";
// Version 2: the counters, times and strings carry a checksum too ("meta_fnv1a64").
// Version 3: "dt_limit", the PCISPH adaptive time-step limit (solver.adaptive_dt).
// Version 4: the scene text is the dataset "/scene_toml" (bytes, with its own checksum) instead
// of a root attribute, which HDF5 limits to 64 KiB (scenes of a few hundred boxes or probes
// failed to checkpoint); "start_kinetic" / "start_potential", the energies of the run's step 0,
// so that a restarted run can still report the drift over the whole run.
// Version 5: the emitter state of open scenes: the dataset "/emitter_layers" (layers emitted per
// [[emitter]]) and the root attributes "next_id", "emitted", "removed". Version 4 files are still
// read (nothing emitted or removed then; emitters did not exist).
constexpr int64_t kFormatVersion = 5;
constexpr int64_t kOldestReadable = 4;
constexpr const char* kChecksumAttr = "fnv1a64";
constexpr const char* kMetaChecksumAttr = "meta_fnv1a64";

// Checksum over everything a checkpoint holds besides the datasets, in a fixed byte layout.
uint64_t metaChecksum(int64_t count, const CheckpointState& st, int64_t version) {
  std::string b;
  auto put = [&b](const void* p, std::size_t n) { b.append(static_cast<const char*>(p), n); };
  const int64_t step = st.step, outputs = st.outputs;
  put(&count, 8), put(&step, 8), put(&outputs, 8);
  put(&st.time, 8), put(&st.dt, 8), put(&st.next_output, 8), put(&st.dt_limit, 8);
  put(&st.start_kinetic, 8), put(&st.start_potential, 8);
  const uint64_t a = st.scene_toml.size(), c = st.scene_hash.size();
  put(&a, 8), b += st.scene_toml, put(&c, 8), b += st.scene_hash;
  if (version >= 5) put(&st.next_id, 8), put(&st.emitted, 8), put(&st.removed, 8);
  return fnv1a64(b.data(), b.size());
}

// Trailer appended after the HDF5 data (HDF5 ignores bytes past its end of allocation): magic,
// size of the HDF5 part and FNV-1a of it, 8 bytes each, little-endian. The reader verifies it
// before HDF5 sees a byte, so a damaged file never reaches HDF5's parser (which has memory
// errors on some corrupted files: fuzz_checkpoint found a use-after-free in H5Aexists of 1.10.8).
constexpr char kTrailerMagic[8] = {'S', 'P', 'H', 'C', 'K', 'S', 'U', 'M'};
constexpr std::size_t kTrailerSize = 24;

uint64_t loadLE64(const unsigned char* p) {
  uint64_t v = 0;
  for (int k = 7; k >= 0; --k) v = (v << 8) | p[k];
  return v;
}

void storeLE64(unsigned char* p, uint64_t v) {
  for (int k = 0; k < 8; ++k) p[k] = static_cast<unsigned char>(v >> (8 * k));
}

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw std::runtime_error("checkpoint '" + path + "': " + what);
}

// ---- writing -----------------------------------------------------------------------------------

void appendTrailer(const std::string& tmp, const std::string& path) {
  std::vector<char> bytes;
  {
    std::ifstream in(tmp, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) bad(path, "cannot read back '" + tmp + "'");
  }
  unsigned char t[kTrailerSize];
  std::memcpy(t, kTrailerMagic, 8);
  storeLE64(t + 8, bytes.size());
  storeLE64(t + 16, fnv1a64(bytes.data(), bytes.size()));
  std::ofstream out(tmp, std::ios::binary | std::ios::app);
  out.write(reinterpret_cast<const char*>(t), kTrailerSize);
  out.close();
  if (!out) bad(path, "cannot append the checksum trailer to '" + tmp + "'");
}

void writeAttr(hid_t obj, const std::string& label, const std::string& name, hid_t file_type,
               hid_t mem_type, const void* data) {
  const std::string what = "attribute '" + name + "'";
  Handle space(check(H5Screate(H5S_SCALAR), label, "cannot create dataspace for " + what),
               H5Sclose);
  Handle attr(check(H5Acreate2(obj, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                    label, "cannot create " + what),
              H5Aclose);
  check(H5Awrite(attr.get(), mem_type, data), label, "cannot write " + what);
  check(attr.close(), label, "cannot close " + what);
}

void writeString(hid_t obj, const std::string& label, const std::string& name,
                 const std::string& value) {
  Handle type(check(H5Tcopy(H5T_C_S1), label, "cannot create string type"), H5Tclose);
  check(H5Tset_size(type.get(), value.size() + 1), label, "cannot size string type");
  check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), label, "cannot set string padding");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), label, "cannot set string character set");
  writeAttr(obj, label, name, type.get(), type.get(), value.c_str());
}

// The dataset /name with v and its checksum; the HDF5 type follows from T (h5::Type).
template <typename T>
void writeArray(hid_t file, const std::string& label, const std::string& name,
                const std::vector<T>& v) {
  const std::string ds = "/" + name;
  const hsize_t n = v.size();
  Handle space(check(H5Screate_simple(1, &n, nullptr), label, "cannot create dataspace for " + ds),
               H5Sclose);
  Handle dset(check(H5Dcreate2(file, ds.c_str(), h5::Type<T>::file(), space.get(), H5P_DEFAULT,
                               H5P_DEFAULT, H5P_DEFAULT),
                    label, "cannot create dataset " + ds),
              H5Dclose);
  if (n > 0)
    check(H5Dwrite(dset.get(), h5::Type<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), label,
          "cannot write dataset " + ds);
  const uint64_t sum = fnv1a64(v.data(), v.size() * sizeof(T));
  writeAttr(dset.get(), label, kChecksumAttr, H5T_STD_U64LE, H5T_NATIVE_UINT64, &sum);
  check(dset.close(), label, "cannot close dataset " + ds);
}

// ---- reading -----------------------------------------------------------------------------------

Handle openAttr(hid_t obj, const std::string& path, const std::string& name, const std::string& on) {
  htri_t r = H5Aexists(obj, name.c_str());
  if (r < 0) fail(path, "cannot look up attribute '" + name + "'" + on);
  if (r == 0) bad(path, "attribute '" + name + "'" + on + " is missing");
  return Handle(check(H5Aopen(obj, name.c_str(), H5P_DEFAULT), path,
                      "cannot open attribute '" + name + "'" + on),
                H5Aclose);
}

template <typename T>
T readScalar(hid_t obj, const std::string& path, const std::string& name, H5T_class_t cls,
             hid_t mem_type, const std::string& on = "") {
  Handle attr = openAttr(obj, path, name, on);
  Handle type(check(H5Aget_type(attr.get()), path, "cannot get type of attribute '" + name + "'"),
              H5Tclose);
  Handle space(check(H5Aget_space(attr.get()), path, "cannot get dataspace of '" + name + "'"),
               H5Sclose);
  if (H5Tget_class(type.get()) != cls || H5Sget_simple_extent_npoints(space.get()) != 1)
    bad(path, "attribute '" + name + "'" + on + " has the wrong type or shape");
  T v{};
  check(H5Aread(attr.get(), mem_type, &v), path, "cannot read attribute '" + name + "'" + on);
  return v;
}

std::string readString(hid_t obj, const std::string& path, const std::string& name) {
  Handle attr = openAttr(obj, path, name, "");
  Handle type(check(H5Aget_type(attr.get()), path, "cannot get type of attribute '" + name + "'"),
              H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) != 0)
    bad(path, "attribute '" + name + "' is not a fixed-length string");
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0) fail(path, "cannot size attribute '" + name + "'");
  // Scene texts are a few kB; a corrupted size must not drive the allocation.
  if (size > (std::size_t(1) << 24))
    bad(path, "attribute '" + name + "' claims " + std::to_string(size) + " bytes; the file is corrupted");
  std::vector<char> buf(size + 1, '\0');
  check(H5Aread(attr.get(), type.get(), buf.data()), path, "cannot read attribute '" + name + "'");
  return std::string(buf.data(), strnlen(buf.data(), size));
}

// Reads /name (n elements of T's type class and size, h5::Type) into v and verifies its checksum.
template <typename T>
void readArray(hid_t file, const std::string& path, const std::string& name, std::vector<T>& v,
               hsize_t n) {
  const std::string ds = "/" + name;
  htri_t r = H5Lexists(file, name.c_str(), H5P_DEFAULT);
  if (r < 0) fail(path, "cannot look up dataset " + ds);
  if (r == 0) bad(path, "dataset " + ds + " is missing");
  Handle dset(check(H5Dopen2(file, ds.c_str(), H5P_DEFAULT), path, "cannot open dataset " + ds),
              H5Dclose);
  Handle type(check(H5Dget_type(dset.get()), path, "cannot get type of dataset " + ds), H5Tclose);
  if (H5Tget_class(type.get()) != h5::Type<T>::cls || H5Tget_size(type.get()) != sizeof(T))
    bad(path, "dataset " + ds + " has the wrong element type");
  Handle space(check(H5Dget_space(dset.get()), path, "cannot get dataspace of dataset " + ds),
               H5Sclose);
  hsize_t dims[H5S_MAX_RANK] = {};
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank != 1 || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 || dims[0] != n)
    bad(path, "dataset " + ds + " has shape [" + (rank == 1 ? std::to_string(dims[0]) : "?") +
                  "] (rank " + std::to_string(rank) + "), expected [" + std::to_string(n) + "]");
  v.assign(std::size_t(n), T{});
  if (n > 0)
    check(H5Dread(dset.get(), h5::Type<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), path,
          "cannot read dataset " + ds + " (truncated or corrupted file?)");
  const uint64_t stored =
      readScalar<uint64_t>(dset.get(), path, kChecksumAttr, H5T_INTEGER, H5T_NATIVE_UINT64,
                           " of dataset " + ds);
  const uint64_t actual = fnv1a64(v.data(), v.size() * sizeof(T));
  if (stored != actual) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "checksum mismatch (stored %016llx, computed %016llx)",
                  static_cast<unsigned long long>(stored), static_cast<unsigned long long>(actual));
    bad(path, "dataset " + ds + ": " + msg + "; the file is corrupted");
  }
}

// Length of the 1-D dataset `name` (for the scene text, whose length is not stored elsewhere);
// a corrupted length beyond `limit` is refused before it drives an allocation.
hsize_t datasetLength(hid_t file, const std::string& path, const std::string& name, std::size_t limit) {
  const std::string ds = "/" + name;
  htri_t r = H5Lexists(file, name.c_str(), H5P_DEFAULT);
  if (r < 0) fail(path, "cannot look up dataset " + ds);
  if (r == 0) bad(path, "dataset " + ds + " is missing");
  Handle dset(check(H5Dopen2(file, ds.c_str(), H5P_DEFAULT), path, "cannot open dataset " + ds),
              H5Dclose);
  Handle space(check(H5Dget_space(dset.get()), path, "cannot get dataspace of dataset " + ds),
               H5Sclose);
  hsize_t dims[H5S_MAX_RANK] = {};
  if (H5Sget_simple_extent_ndims(space.get()) != 1 ||
      H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0)
    bad(path, "dataset " + ds + " is not one-dimensional");
  if (dims[0] > limit)
    bad(path, "dataset " + ds + " claims " + std::to_string(dims[0]) + " bytes (at most " +
                  std::to_string(limit) + "); the file is corrupted");
  return dims[0];
}

bool parseName(const std::string& name, long long* step) {
  // checkpoint_<8+ digits>.h5
  const std::string pre = "checkpoint_", suf = ".h5";
  if (name.size() <= pre.size() + suf.size() || name.rfind(pre, 0) != 0 ||
      name.compare(name.size() - suf.size(), suf.size(), suf) != 0)
    return false;
  const std::string digits = name.substr(pre.size(), name.size() - pre.size() - suf.size());
  if (digits.size() < 8 || digits.find_first_not_of("0123456789") != std::string::npos) return false;
  *step = std::stoll(digits);
  return true;
}

}  // namespace

uint64_t fnv1a64(const void* data, std::size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < bytes; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

void writeCheckpoint(const std::string& path, const CheckpointState& st, int version) {
  const int64_t format = version == 0 ? kFormatVersion : version;
  if (format < kOldestReadable || format > kFormatVersion)
    throw std::invalid_argument("writeCheckpoint: format version " + std::to_string(format));
  if (format < 5 && (!st.emitter_layers.empty() || st.emitted != 0 || st.removed != 0))
    throw std::invalid_argument("writeCheckpoint: format 4 holds no emitter state");
  const ParticleStore& s = st.particles;
  const std::size_t n = s.size();
  s.forEachField([n](const char* name, const auto& v) {
    if (v.size() != n)
      throw std::invalid_argument(std::string("writeCheckpoint: array '") + name + "' holds " +
                                  std::to_string(v.size()) + " values, x holds " +
                                  std::to_string(n));
  });
  const std::string tmp = path + ".tmp";
  std::remove(tmp.c_str());  // a stale temporary left by a crashed run
  try {
    ErrorSilencer quiet;
    Handle fapl = h5::makeFapl(path);
    Handle file(check(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), path,
                      "cannot create file '" + tmp + "'"),
                H5Fclose);
    const hid_t f = file.get();
    // Every particle array, named as in the store, in its order (the order of the datasets in
    // the file): float32 and uint32, little-endian.
    s.forEachField([&](const char* name, const auto& v) { writeArray(f, path, name, v); });
    writeString(f, path, "format", kFormat);
    writeAttr(f, path, "format_version", H5T_STD_I64LE, H5T_NATIVE_INT64, &format);
    const int64_t count = int64_t(n), step = st.step, outputs = st.outputs;
    writeAttr(f, path, "particles", H5T_STD_I64LE, H5T_NATIVE_INT64, &count);
    writeAttr(f, path, "step", H5T_STD_I64LE, H5T_NATIVE_INT64, &step);
    writeAttr(f, path, "outputs", H5T_STD_I64LE, H5T_NATIVE_INT64, &outputs);
    writeAttr(f, path, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &st.time);
    writeAttr(f, path, "dt", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &st.dt);
    writeAttr(f, path, "dt_limit", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &st.dt_limit);
    writeAttr(f, path, "next_output", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &st.next_output);
    if (st.scene_toml.size() > kMaxCheckpointSceneBytes)
      bad(path, "the scene text is " + std::to_string(st.scene_toml.size()) + " bytes, more than "
                "the " + std::to_string(kMaxCheckpointSceneBytes) + " a checkpoint holds");
    const std::vector<uint8_t> text(st.scene_toml.begin(), st.scene_toml.end());
    writeArray(f, path, "scene_toml", text);
    writeAttr(f, path, "start_kinetic", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &st.start_kinetic);
    writeAttr(f, path, "start_potential", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &st.start_potential);
    writeString(f, path, "scene_hash", st.scene_hash);
    if (format >= 5) {
      writeArray(f, path, "emitter_layers", st.emitter_layers);
      writeAttr(f, path, "next_id", H5T_STD_I64LE, H5T_NATIVE_INT64, &st.next_id);
      writeAttr(f, path, "emitted", H5T_STD_I64LE, H5T_NATIVE_INT64, &st.emitted);
      writeAttr(f, path, "removed", H5T_STD_I64LE, H5T_NATIVE_INT64, &st.removed);
    }
    const uint64_t meta = metaChecksum(count, st, format);
    writeAttr(f, path, kMetaChecksumAttr, H5T_STD_U64LE, H5T_NATIVE_UINT64, &meta);
    check(file.close(), path, "cannot close file");
    appendTrailer(tmp, path);
    h5::syncFile(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  h5::renameInto(tmp, path);
  h5::syncDirectory(fs::path(path).parent_path().string());
}

namespace {

// Validation and reading of an open checkpoint file; path names it in messages.
// image_size: bytes of the file, which bound the scene text (it is stored unfiltered).
CheckpointState readOpenCheckpoint(hid_t f, const std::string& path, std::size_t image_size) {
  htri_t has_format = H5Aexists(f, "format");
  if (has_format <= 0 || readString(f, path, "format") != kFormat)
    bad(path, "not an sph checkpoint (root attribute 'format' is not '" + std::string(kFormat) + "')");
  const auto version = readScalar<int64_t>(f, path, "format_version", H5T_INTEGER, H5T_NATIVE_INT64);
  if (version < kOldestReadable || version > kFormatVersion)
    bad(path, "unsupported checkpoint format version " + std::to_string(version) + " (this sph "
              "reads versions " + std::to_string(kOldestReadable) + " to " +
              std::to_string(kFormatVersion) + ")" +
              (version < kOldestReadable ? "; it was written by an older sph: continue that run "
                                           "with the build that wrote it, or start it again"
                                         : ""));
  CheckpointState st;
  const auto count = readScalar<int64_t>(f, path, "particles", H5T_INTEGER, H5T_NATIVE_INT64);
  if (count < 0) bad(path, "negative particle count");
  const hsize_t n = hsize_t(count);
  ParticleStore& s = st.particles;
  s.forEachField([&](const char* name, auto& v) { readArray(f, path, name, v, n); });
  st.step = readScalar<int64_t>(f, path, "step", H5T_INTEGER, H5T_NATIVE_INT64);
  st.outputs = readScalar<int64_t>(f, path, "outputs", H5T_INTEGER, H5T_NATIVE_INT64);
  st.time = readScalar<double>(f, path, "time", H5T_FLOAT, H5T_NATIVE_DOUBLE);
  st.dt = readScalar<double>(f, path, "dt", H5T_FLOAT, H5T_NATIVE_DOUBLE);
  st.dt_limit = readScalar<double>(f, path, "dt_limit", H5T_FLOAT, H5T_NATIVE_DOUBLE);
  st.next_output = readScalar<double>(f, path, "next_output", H5T_FLOAT, H5T_NATIVE_DOUBLE);
  {
    std::vector<uint8_t> text;
    readArray(f, path, "scene_toml", text,
              datasetLength(f, path, "scene_toml", std::min(kMaxCheckpointSceneBytes, image_size)));
    st.scene_toml.assign(text.begin(), text.end());
  }
  st.start_kinetic = readScalar<double>(f, path, "start_kinetic", H5T_FLOAT, H5T_NATIVE_DOUBLE);
  st.start_potential = readScalar<double>(f, path, "start_potential", H5T_FLOAT, H5T_NATIVE_DOUBLE);
  st.scene_hash = readString(f, path, "scene_hash");
  if (version >= 5) {
    const hsize_t ne = datasetLength(f, path, "emitter_layers", 1u << 20);
    readArray(f, path, "emitter_layers", st.emitter_layers, ne);
    st.next_id = readScalar<int64_t>(f, path, "next_id", H5T_INTEGER, H5T_NATIVE_INT64);
    st.emitted = readScalar<int64_t>(f, path, "emitted", H5T_INTEGER, H5T_NATIVE_INT64);
    st.removed = readScalar<int64_t>(f, path, "removed", H5T_INTEGER, H5T_NATIVE_INT64);
    if (st.emitted < 0 || st.removed < 0 || st.next_id < -1)
      bad(path, "negative emitter counts (next_id, emitted or removed); the file is corrupted");
    for (int64_t k : st.emitter_layers)
      if (k < 0) bad(path, "a negative layer count in /emitter_layers; the file is corrupted");
  }
  const uint64_t stored =
      readScalar<uint64_t>(f, path, kMetaChecksumAttr, H5T_INTEGER, H5T_NATIVE_UINT64);
  if (stored != metaChecksum(count, st, version))
    bad(path, "checksum mismatch in the step counters, times or scene text (root attributes); "
              "the file is corrupted");
  return st;
}

}  // namespace

CheckpointState readCheckpoint(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) bad(path, "no such file");
  std::vector<char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) bad(path, "cannot open the file for reading");
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) bad(path, "cannot read the file");
  }
  return readCheckpointBytes(bytes.data(), bytes.size(), path);
}

CheckpointState readCheckpointBytes(const void* data, std::size_t size, const std::string& label) {
  const auto* p = static_cast<const unsigned char*>(data);
  if (size < kTrailerSize || std::memcmp(p + size - kTrailerSize, kTrailerMagic, 8) != 0)
    bad(label, "not an sph checkpoint, or truncated (no checksum trailer at the end of the file)");
  const uint64_t n = loadLE64(p + size - 16), stored = loadLE64(p + size - 8);
  if (n != size - kTrailerSize)
    bad(label, "truncated or extended: the trailer records " + std::to_string(n) +
                   " bytes of HDF5 data, the file holds " + std::to_string(size - kTrailerSize));
  const uint64_t actual = fnv1a64(p, std::size_t(n));
  if (stored != actual) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "whole-file checksum mismatch (stored %016llx, computed %016llx)",
                  static_cast<unsigned long long>(stored), static_cast<unsigned long long>(actual));
    bad(label, std::string(msg) + "; the file is corrupted");
  }
  return readCheckpointImage(p, std::size_t(n), label);
}

CheckpointState readCheckpointImage(const void* data, std::size_t size, const std::string& label) {
  ErrorSilencer quiet;
  if (size == 0) bad(label, "empty file image");
  Handle fapl(check(H5Pcreate(H5P_FILE_ACCESS), label, "cannot create file access property list"),
              H5Pclose);
  check(H5Pset_fapl_core(fapl.get(), 1 << 16, false), label, "cannot select the core driver");
  check(H5Pset_file_image(fapl.get(), const_cast<void*>(data), size), label,
        "cannot set the file image");
  // The core driver refuses a name that exists on disk: give it one that cannot.
  Handle file(check(H5Fopen("<memory>/checkpoint-image.h5", H5F_ACC_RDONLY, fapl.get()), label,
                    "cannot open checkpoint image (truncated, or not an HDF5 file?)"),
              H5Fclose);
  CheckpointState st = readOpenCheckpoint(file.get(), label, size);
  check(file.close(), label, "cannot close file image");
  return st;
}

std::string checkpointName(long long step) {
  char name[64];
  std::snprintf(name, sizeof name, "checkpoint_%08lld.h5", step);
  return name;
}

std::vector<long long> listCheckpoints(const std::string& dir) {
  std::vector<long long> steps;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir.empty() ? "." : dir, ec)) {
    long long step = 0;
    if (e.is_regular_file(ec) && parseName(e.path().filename().string(), &step))
      steps.push_back(step);
  }
  std::sort(steps.begin(), steps.end());
  return steps;
}

std::string latestCheckpoint(const std::string& dir) {
  const std::vector<long long> steps = listCheckpoints(dir);
  if (steps.empty()) return "";
  return h5::joinPath(dir, checkpointName(steps.back()));
}

void pruneCheckpoints(const std::string& dir, int keep) {
  const std::vector<long long> steps = listCheckpoints(dir);
  const std::size_t k = std::size_t(std::max(keep, 0));
  for (std::size_t i = 0; i + k < steps.size(); ++i)
    std::remove(h5::joinPath(dir, checkpointName(steps[i])).c_str());
  if (steps.size() > k) h5::syncDirectory(dir);
}

}  // namespace sph
