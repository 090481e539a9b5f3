// HDF5 step files (C API) and the XDMF series that indexes them.
//
// Files are opened with an explicit sec2 (POSIX) file access property list, never MPI-IO, so the
// writer works with serial and parallel HDF5 builds alike and whether or not MPI is initialised.
// Every HDF5 call is checked; automatic error-stack printing is suppressed while we work and the
// innermost HDF5 error message is put into the std::runtime_error instead, together with the file
// and the dataset or attribute concerned.
//
// Crash safety: each file is written to "<name>.tmp", closed, fsync'ed and then rename()d onto
// its final name, so a reader (or a restart) never sees a half-written file under that name.
#include "io/hdf5_writer.h"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <filesystem>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "common.cuh"
#include "io/h5_util.h"
#include "io/xdmf.h"

namespace sph {

namespace {

constexpr const char* kXdmfName = "series.xdmf";
constexpr const char* kBoundaryName = "boundary.h5";

using h5::check;
using h5::ErrorSilencer;
using h5::fail;
using h5::Handle;
using h5::isDirectory;
using h5::joinPath;
using h5::makeFapl;
using h5::renameInto;
using h5::syncDirectory;
using h5::syncFile;

// ---- writing -----------------------------------------------------------------------------------

class H5Out {
 public:
  // label: the name used in error messages (the final file name); actual: the file created.
  H5Out(const std::string& actual, std::string label) : m_label(std::move(label)) {
    Handle fapl = makeFapl(m_label);
    m_file = Handle(check(H5Fcreate(actual.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()),
                          m_label, "cannot create file '" + actual + "'"),
                    H5Fclose);
  }
#ifdef SPH_HDF5_PARALLEL
  // Collective: every rank of comm opens the file through MPI-IO.
  H5Out(const std::string& actual, std::string label, MPI_Comm comm) : m_label(std::move(label)) {
    Handle fapl(check(H5Pcreate(H5P_FILE_ACCESS), m_label, "cannot create file access list"),
                H5Pclose);
    check(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), m_label, "cannot select MPI-IO");
    m_file = Handle(check(H5Fcreate(actual.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()),
                          m_label, "cannot create file '" + actual + "'"),
                    H5Fclose);
    m_xfer = Handle(check(H5Pcreate(H5P_DATASET_XFER), m_label, "cannot create transfer list"),
                    H5Pclose);
    check(H5Pset_dxpl_mpio(m_xfer.get(), H5FD_MPIO_COLLECTIVE), m_label,
          "cannot select collective transfers");
  }

  // Collective: a rows x cols dataset of which this rank writes the given rows (its local data
  // holds those rows in order, cols values each). Every rank calls it, with or without rows.
  void datasetRows(const std::string& name, hid_t file_type, hid_t mem_type, const void* data,
                   hsize_t rows, hsize_t cols, const std::vector<hsize_t>& my_rows) {
    const std::string ds = "/" + name;
    const int rank = cols ? 2 : 1;
    Handle space, dset;
    create(ds, file_type, rows, cols, space, dset);
    const hsize_t per = cols ? cols : 1;
    const hsize_t n = hsize_t(my_rows.size()) * per;
    Handle mem(check(H5Screate_simple(1, &n, nullptr), m_label, "cannot create memory space"),
               H5Sclose);
    if (n == 0) {
      check(H5Sselect_none(space.get()), m_label, "cannot select nothing in " + ds);
      check(H5Sselect_none(mem.get()), m_label, "cannot select nothing in memory");
    } else {
      std::vector<hsize_t> coords(std::size_t(n) * std::size_t(rank));
      std::size_t c = 0;
      for (hsize_t r : my_rows)
        for (hsize_t k = 0; k < per; ++k) {
          coords[c++] = r;
          if (cols) coords[c++] = k;
        }
      check(H5Sselect_elements(space.get(), H5S_SELECT_SET, std::size_t(n), coords.data()),
            m_label, "cannot select rows of " + ds);
    }
    if (rows > 0)
      check(H5Dwrite(dset.get(), mem_type, mem.get(), space.get(), m_xfer.get(),
                     n ? data : nullptr),
            m_label, "cannot write dataset " + ds);
    check(dset.close(), m_label, "cannot close dataset " + ds);
  }
#endif

  // rows x cols dataset (cols == 0: one-dimensional).
  void dataset(const std::string& name, hid_t file_type, hid_t mem_type, const void* data,
               hsize_t rows, hsize_t cols) {
    const std::string ds = "/" + name;
    Handle space, dset;
    create(ds, file_type, rows, cols, space, dset);
    if (rows > 0)
      check(H5Dwrite(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), m_label,
            "cannot write dataset " + ds);
    check(dset.close(), m_label, "cannot close dataset " + ds);
  }

  void int64s(const std::string& name, const std::vector<int64_t>& v) {
    dataset(name, H5T_STD_I64LE, H5T_NATIVE_INT64, v.data(), v.size(), 0);
  }

  void attribute(const std::string& name, hid_t file_type, hid_t mem_type, const void* data) {
    const std::string what = "attribute '" + name + "'";
    Handle space(check(H5Screate(H5S_SCALAR), m_label, "cannot create dataspace for " + what),
                 H5Sclose);
    Handle attr(check(H5Acreate2(m_file.get(), name.c_str(), file_type, space.get(), H5P_DEFAULT,
                                 H5P_DEFAULT),
                      m_label, "cannot create " + what),
                H5Aclose);
    check(H5Awrite(attr.get(), mem_type, data), m_label, "cannot write " + what);
    check(attr.close(), m_label, "cannot close " + what);
  }
  void attrString(const std::string& name, const std::string& value) {
    Handle type(check(H5Tcopy(H5T_C_S1), m_label, "cannot create string type"), H5Tclose);
    check(H5Tset_size(type.get(), value.size() + 1), m_label, "cannot size string type");
    check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), m_label, "cannot set string padding");
    check(H5Tset_cset(type.get(), H5T_CSET_UTF8), m_label, "cannot set string character set");
    attribute(name, type.get(), type.get(), value.c_str());
  }
  void attrDouble(const std::string& name, double v) {
    attribute(name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v);
  }
  void attrInt64(const std::string& name, int64_t v) {
    attribute(name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v);
  }

  void close() {
    m_xfer.close();
    check(m_file.close(), m_label, "cannot close file");
  }

 private:
  // The rows x cols (cols == 0: one-dimensional) dataspace and dataset ds of the file.
  void create(const std::string& ds, hid_t file_type, hsize_t rows, hsize_t cols, Handle& space,
              Handle& dset) {
    hsize_t dims[2] = {rows, cols};
    space = Handle(check(H5Screate_simple(cols ? 2 : 1, dims, nullptr), m_label,
                         "cannot create dataspace for dataset " + ds),
                   H5Sclose);
    dset = Handle(check(H5Dcreate2(m_file.get(), ds.c_str(), file_type, space.get(), H5P_DEFAULT,
                                   H5P_DEFAULT, H5P_DEFAULT),
                        m_label, "cannot create dataset " + ds),
                  H5Dclose);
  }

  std::string m_label;
  Handle m_file;
  Handle m_xfer;
};

// Indices of the particles of one kind, ordered by id (ties by index, so the order is defined).
std::vector<std::size_t> selectById(const ParticleStore& s, uint32_t kind) {
  std::vector<std::size_t> idx;
  idx.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.kind[i] == kind) idx.push_back(i);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    return s.id[a] != s.id[b] ? s.id[a] < s.id[b] : a < b;
  });
  return idx;
}

// ---- the step fields (step_fields.h) ------------------------------------------------------------

// Calls f(array) with the store array named `name` (a ParticleStore::forEachField name).
template <class Store, class F>
void withStoreArray(Store& s, const char* name, F&& f) {
  bool found = false;
  s.forEachField([&](const char* n, auto& v) {
    if (!found && std::strcmp(n, name) == 0) {
      found = true;
      f(v);
    }
  });
  if (!found)
    throw std::logic_error(std::string("kStepFields names '") + name +
                           "', which is not a ParticleStore field");
}

// Calls f(T{}) with the element type T of a step dataset of type t.
template <class F>
void withElementType(StepFieldType t, F&& f) {
  if (t == StepFieldType::Int64) f(int64_t{});
  else f(float{});
}

// Columns of a field's dataset as H5Out and H5In take them (0: one-dimensional).
hsize_t columns(const StepField& f) { return f.components > 1 ? hsize_t(f.components) : 0; }

// The fields of boundary.h5 (static particles): position and id.
OutputFields boundaryFields() {
  OutputFields on;
  for (const StepField& f : kStepFields)
    if (f.enabled) on.*f.enabled = f.enabled == &OutputFields::id;
  return on;
}

void checkStore(const ParticleStore& s, const OutputFields& on) {
  const std::size_t n = s.size();
  bool ok = s.id.size() == n && s.kind.size() == n;  // selectById
  for (const StepField& f : kStepFields)
    if (stepFieldEnabled(f, on))
      for (int c = 0; c < f.components; ++c)
        withStoreArray(s, f.store[c], [&](const auto& v) { ok = ok && v.size() == n; });
  if (!ok) throw std::invalid_argument("OutputWriter: ParticleStore arrays have different sizes");
}

// Writes the enabled fields of the particles idx of s in table order, each dataset followed by
// its units attribute. rows == nullptr: this process writes the whole file, rows 0..n-1; else a
// collective write (every rank calls it) of a file of `total` rows, these particles at `rows`.
void writeStepFields(H5Out& out, const ParticleStore& s, const std::vector<std::size_t>& idx,
                     const OutputFields& on, const std::vector<hsize_t>* rows, hsize_t total) {
  const std::size_t n = idx.size();
  for (const StepField& f : kStepFields) {
    if (!stepFieldEnabled(f, on)) continue;
    withElementType(f.type, [&](auto zero) {
      using T = decltype(zero);
      const std::size_t c = std::size_t(f.components);
      std::vector<T> buf(n * c);
      for (std::size_t j = 0; j < c; ++j)
        withStoreArray(s, f.store[j], [&](const auto& v) {
          for (std::size_t k = 0; k < n; ++k) buf[c * k + j] = static_cast<T>(v[idx[k]]);
        });
#ifdef SPH_HDF5_PARALLEL
      if (rows) {
        out.datasetRows(f.name, h5::Type<T>::file(), h5::Type<T>::mem(), buf.data(), total,
                        columns(f), *rows);
        return;
      }
#endif
      out.dataset(f.name, h5::Type<T>::file(), h5::Type<T>::mem(), buf.data(), n, columns(f));
    });
    out.attrString(std::string("units/") + f.name, f.units);
  }
}

// The XDMF attributes of a file of the enabled fields: all but position, the geometry.
std::vector<XdmfAttribute> xdmfAttributes(const OutputFields& on) {
  std::vector<XdmfAttribute> a;
  for (const StepField& f : kStepFields)
    if (stepFieldEnabled(f, on) && std::strcmp(f.name, "position") != 0)
      a.push_back({f.name, f.components, f.type == StepFieldType::Int64});
  return a;
}

// Root attributes every particle file carries: particle count and run metadata.
void writeRunAttributes(H5Out& out, const RunMetadata& meta, std::size_t particles) {
  out.attrInt64("particles", static_cast<int64_t>(particles));
  out.attrString("version", meta.version);
  out.attrString("git_hash", meta.git_hash);
  out.attrString("scene_hash", meta.scene_hash);
  out.attrString("scene", meta.scene_name);
  out.attrString("backend", meta.backend);
}

struct StepInfo {
  long long step;
  double time;
};

// Writes the particles idx of s to path (via path.tmp and rename).
void writeParticleFile(const std::string& path, const ParticleStore& s,
                       const std::vector<std::size_t>& idx, const OutputFields& f,
                       const RunMetadata& meta, const StepInfo* info) {
  const std::string tmp = path + ".tmp";
  std::remove(tmp.c_str());  // a stale temporary left by a crashed run
  try {
    ErrorSilencer quiet;
    H5Out out(tmp, path);
    const std::size_t n = idx.size();
    writeStepFields(out, s, idx, f, nullptr, n);
    std::vector<int64_t> conn(n);
    std::iota(conn.begin(), conn.end(), int64_t{0});
    out.int64s("connectivity", conn);
    if (info) {
      out.attrDouble("time", info->time);
      out.attrInt64("step", static_cast<int64_t>(info->step));
      out.attrString("units/time", kStepTimeUnits);
    }
    writeRunAttributes(out, meta, n);
    out.close();
    syncFile(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  renameInto(tmp, path);
}

// ---- reading -----------------------------------------------------------------------------------

class H5In {
 public:
  explicit H5In(const std::string& path) : m_path(path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
      int err = errno;
      throw std::runtime_error("cannot open HDF5 file '" + path + "': " + std::strerror(err));
    }
    Handle fapl = makeFapl(path);
    m_file = Handle(check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), path,
                          "cannot open file (not an HDF5 file?)"),
                    H5Fclose);
  }

  bool hasDataset(const std::string& name) {
    htri_t r = H5Lexists(m_file.get(), name.c_str(), H5P_DEFAULT);
    if (r < 0) fail(m_path, "cannot look up dataset /" + name);
    return r > 0;
  }

  // Reads a dataset of the given type class and exact shape (cols == 0: one-dimensional).
  void read(const std::string& name, H5T_class_t cls, hid_t mem_type, void* data, hsize_t rows,
            hsize_t cols, hsize_t* rows_out = nullptr) {
    const std::string ds = "/" + name;
    Handle dset(check(H5Dopen2(m_file.get(), ds.c_str(), H5P_DEFAULT), m_path,
                      "cannot open dataset " + ds),
                H5Dclose);
    Handle type(check(H5Dget_type(dset.get()), m_path, "cannot get type of dataset " + ds),
                H5Tclose);
    if (H5Tget_class(type.get()) != cls)
      throw std::runtime_error("HDF5 file '" + m_path + "': dataset " + ds +
                               " has the wrong type (expected " +
                               (cls == H5T_FLOAT ? "float" : "integer") + ")");
    Handle space(check(H5Dget_space(dset.get()), m_path, "cannot get dataspace of " + ds),
                 H5Sclose);
    int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) fail(m_path, "cannot get rank of dataset " + ds);
    hsize_t dims[H5S_MAX_RANK] = {};
    if (rank > 0) check(H5Sget_simple_extent_dims(space.get(), dims, nullptr), m_path,
                        "cannot get dimensions of dataset " + ds);
    const int want_rank = cols ? 2 : 1;
    const bool shape_ok = rank == want_rank && (rows_out || dims[0] == rows) &&
                          (want_rank == 1 || dims[1] == cols);
    if (!shape_ok) {
      std::string got;
      for (int i = 0; i < rank; ++i) got += (i ? " x " : "") + std::to_string(dims[i]);
      std::string want = (rows_out ? std::string("N") : std::to_string(rows)) +
                         (cols ? " x " + std::to_string(cols) : std::string());
      throw std::runtime_error("HDF5 file '" + m_path + "': dataset " + ds + " has shape [" +
                               got + "], expected [" + want + "]");
    }
    if (rows_out) {
      *rows_out = dims[0];
      return;  // shape query only; the caller reads again with a buffer
    }
    if (rows > 0)
      check(H5Dread(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), m_path,
            "cannot read dataset " + ds);
  }

  bool hasAttribute(const std::string& name) {
    htri_t r = H5Aexists(m_file.get(), name.c_str());
    if (r < 0) fail(m_path, "cannot look up attribute '" + name + "'");
    return r > 0;
  }

  // Opens a root attribute holding exactly one value; returns it and its type.
  Handle openAttribute(const std::string& name, Handle& type) {
    Handle attr(check(H5Aopen(m_file.get(), name.c_str(), H5P_DEFAULT), m_path,
                      "cannot open attribute '" + name + "'"),
                H5Aclose);
    type = Handle(check(H5Aget_type(attr.get()), m_path, "cannot get type of attribute '" + name + "'"),
                  H5Tclose);
    Handle space(check(H5Aget_space(attr.get()), m_path, "cannot get dataspace of attribute '" + name + "'"),
                 H5Sclose);
    if (H5Sget_simple_extent_npoints(space.get()) != 1)
      throw std::runtime_error("HDF5 file '" + m_path + "': attribute '" + name +
                               "' is not a single value");
    return attr;
  }

  template <typename T>
  T numericAttribute(const std::string& name, H5T_class_t cls, hid_t mem_type) {
    if (!hasAttribute(name))
      throw std::runtime_error("HDF5 file '" + m_path + "': attribute '" + name + "' is missing");
    Handle type;
    Handle attr = openAttribute(name, type);
    if (H5Tget_class(type.get()) != cls)
      throw std::runtime_error("HDF5 file '" + m_path + "': attribute '" + name +
                               "' has the wrong type");
    T v{};
    check(H5Aread(attr.get(), mem_type, &v), m_path, "cannot read attribute '" + name + "'");
    return v;
  }

  std::string stringAttribute(const std::string& name) {
    Handle type;
    Handle attr = openAttribute(name, type);
    if (H5Tget_class(type.get()) != H5T_STRING)
      throw std::runtime_error("HDF5 file '" + m_path + "': attribute '" + name +
                               "' is not a string");
    const std::string what = "cannot read attribute '" + name + "'";
    htri_t vlen = H5Tis_variable_str(type.get());
    if (vlen < 0) fail(m_path, what);
    if (vlen > 0) {
      Handle mem(check(H5Tcopy(H5T_C_S1), m_path, what), H5Tclose);
      check(H5Tset_size(mem.get(), H5T_VARIABLE), m_path, what);
      check(H5Tset_cset(mem.get(), H5Tget_cset(type.get())), m_path, what);
      char* s = nullptr;
      check(H5Aread(attr.get(), mem.get(), &s), m_path, what);
      std::string v = s ? s : "";
      if (s) H5free_memory(s);
      return v;
    }
    std::size_t size = H5Tget_size(type.get());
    if (size == 0) fail(m_path, what);
    std::vector<char> buf(size + 1, '\0');
    check(H5Aread(attr.get(), type.get(), buf.data()), m_path, what);
    std::string v(buf.data(), strnlen(buf.data(), size));
    if (H5Tget_strpad(type.get()) == H5T_STR_SPACEPAD)
      v.erase(v.find_last_not_of(' ') + 1);
    return v;
  }

 private:
  std::string m_path;
  Handle m_file;
};

}  // namespace

// ---- OutputWriter ------------------------------------------------------------------------------

OutputWriter::OutputWriter(std::string dir, RunMetadata meta, OutputFields fields)
    : m_dir(std::move(dir)), m_meta(std::move(meta)), m_fields(fields) {
  if (!isDirectory(m_dir.empty() ? "." : m_dir))
    throw std::runtime_error("output directory '" + m_dir + "' does not exist");
}

std::string OutputWriter::writeStep(long long step, double time, const ParticleStore& s) {
  if (step < 0) throw std::invalid_argument("OutputWriter::writeStep: negative step number");
  if (!std::isfinite(time)) throw std::invalid_argument("OutputWriter::writeStep: non-finite time");
  checkStore(s, m_fields);
  char name[64];
  std::snprintf(name, sizeof name, "step_%06lld.h5", step);
  const std::string path = joinPath(m_dir, name);

  const std::vector<std::size_t> idx = selectById(s, kFluid);
  const StepInfo info{step, time};
  writeParticleFile(path, s, idx, m_fields, m_meta, &info);

  addEntry(Entry{step, time, name, idx.size()});
  writeXdmf();
  return path;
}

void OutputWriter::addEntry(const Entry& e) {
  auto it = std::find_if(m_entries.begin(), m_entries.end(),
                         [&e](const Entry& x) { return x.step == e.step; });
  if (it != m_entries.end()) {
    *it = e;  // the same step written again (e.g. after a restart): replace it
  } else {
    m_entries.push_back(e);
    std::stable_sort(m_entries.begin(), m_entries.end(),
                     [](const Entry& a, const Entry& b) { return a.step < b.step; });
  }
}

bool OutputWriter::parallelAvailable() {
#ifdef SPH_HDF5_PARALLEL
  return true;
#else
  return false;
#endif
}

std::string OutputWriter::writeStepCollective(MPI_Comm comm, long long step, double time,
                                              const ParticleStore& owned) {
#ifndef SPH_HDF5_PARALLEL
  (void)comm, (void)step, (void)time, (void)owned;
  throw std::logic_error("OutputWriter::writeStepCollective: this HDF5 is not parallel");
#else
  if (step < 0) throw std::invalid_argument("OutputWriter::writeStep: negative step number");
  checkStore(owned, m_fields);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  char name[64];
  std::snprintf(name, sizeof name, "step_%06lld.h5", step);
  const std::string path = joinPath(m_dir, name);
  const std::string tmp = path + ".tmp";

  // Rows in id order. Closed scenes number their fluid 0..n-1, so a particle's row is its id and
  // each rank writes its own fluid straight into its rows. Open scenes (emitters: ids after the
  // walls'; outflow: ids missing) have gaps: then every rank learns every fluid id (one
  // all-gather of 4 bytes a particle) and a particle's row is the rank of its id among them.
  const std::vector<std::size_t> idx = selectById(owned, kFluid);
  unsigned long long local = idx.size(), total = 0, max_id = 0, local_max = 0;
  for (std::size_t i : idx) local_max = std::max<unsigned long long>(local_max, owned.id[i]);
  MPI_Allreduce(&local, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
  MPI_Allreduce(&local_max, &max_id, 1, MPI_UNSIGNED_LONG_LONG, MPI_MAX, comm);
  std::vector<hsize_t> rows(idx.size());
  if (total == 0 || max_id + 1 == total) {
    for (std::size_t k = 0; k < idx.size(); ++k) rows[k] = owned.id[idx[k]];
  } else {
    int size = 1;
    MPI_Comm_size(comm, &size);
    if (total > uint64_t(std::numeric_limits<int>::max()))
      throw std::runtime_error("OutputWriter::writeStepCollective: more than 2^31 fluid particles "
                               "with gaps in their ids");
    std::vector<uint32_t> mine(idx.size());
    for (std::size_t k = 0; k < idx.size(); ++k) mine[k] = owned.id[idx[k]];
    int n = int(mine.size());
    std::vector<int> counts(size), displs(size + 1, 0);
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
    for (int r = 0; r < size; ++r) displs[r + 1] = displs[r] + counts[r];
    std::vector<uint32_t> all(static_cast<std::size_t>(displs[size]));
    MPI_Allgatherv(mine.data(), n, MPI_UINT32_T, all.data(), counts.data(), displs.data(),
                   MPI_UINT32_T, comm);
    std::sort(all.begin(), all.end());
    for (std::size_t k = 0; k < idx.size(); ++k)
      rows[k] = hsize_t(std::lower_bound(all.begin(), all.end(), mine[k]) - all.begin());
  }
  if (rank == 0) std::remove(tmp.c_str());
  MPI_Barrier(comm);
  {
    ErrorSilencer quiet;
    H5Out out(tmp, path, comm);
    writeStepFields(out, owned, idx, m_fields, &rows, total);
    std::vector<int64_t> conn(rows.begin(), rows.end());  // row r holds r
    out.datasetRows("connectivity", H5T_STD_I64LE, H5T_NATIVE_INT64, conn.data(), total, 0, rows);
    out.attrDouble("time", time);
    out.attrInt64("step", static_cast<int64_t>(step));
    out.attrString("units/time", kStepTimeUnits);
    writeRunAttributes(out, m_meta, total);
    out.close();
  }
  MPI_Barrier(comm);
  if (rank == 0) {
    syncFile(tmp);
    renameInto(tmp, path);
  }
  addEntry(Entry{step, time, name, std::size_t(total)});
  if (rank == 0) writeXdmf();
  MPI_Barrier(comm);
  return path;
#endif
}

std::string OutputWriter::writeBoundary(const ParticleStore& s) {
  const OutputFields f = boundaryFields();
  checkStore(s, f);
  const std::string path = joinPath(m_dir, kBoundaryName);
  const std::vector<std::size_t> idx = selectById(s, kBoundary);
  writeParticleFile(path, s, idx, f, m_meta, nullptr);
  m_boundary_file = kBoundaryName;
  m_boundary_count = idx.size();
  writeXdmf();
  return path;
}

void OutputWriter::adoptExisting(long long max_step) {
  ErrorSilencer quiet;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(m_dir.empty() ? "." : m_dir, ec)) {
    const std::string name = e.path().filename().string();
    long long step = -1;
    char tail = 0;
    // exactly step_<digits>.h5 (not .h5.tmp)
    if (name.size() < 9 || name.rfind("step_", 0) != 0 || e.path().extension() != ".h5" ||
        std::sscanf(name.c_str(), "step_%lld.h5%c", &step, &tail) != 1 || step < 0)
      continue;
    if (step > max_step) continue;
    H5In in(e.path().string());
    const double time = in.numericAttribute<double>("time", H5T_FLOAT, H5T_NATIVE_DOUBLE);
    const auto count = in.numericAttribute<int64_t>("particles", H5T_INTEGER, H5T_NATIVE_INT64);
    Entry entry{step, time, name, std::size_t(count)};
    auto it = std::find_if(m_entries.begin(), m_entries.end(),
                           [step](const Entry& x) { return x.step == step; });
    if (it != m_entries.end()) *it = entry;
    else m_entries.push_back(entry);
  }
  if (ec) throw std::runtime_error("cannot list output folder '" + m_dir + "': " + ec.message());
  std::stable_sort(m_entries.begin(), m_entries.end(),
                   [](const Entry& a, const Entry& b) { return a.step < b.step; });
  const std::string bpath = joinPath(m_dir, kBoundaryName);
  if (std::filesystem::exists(bpath, ec)) {
    H5In in(bpath);
    m_boundary_file = kBoundaryName;
    m_boundary_count =
        std::size_t(in.numericAttribute<int64_t>("particles", H5T_INTEGER, H5T_NATIVE_INT64));
  }
  writeXdmf();
}

void OutputWriter::writeXdmf() const {
  const std::vector<XdmfAttribute> attributes = xdmfAttributes(m_fields);
  std::vector<XdmfGridEntry> steps;
  steps.reserve(m_entries.size());
  for (const auto& e : m_entries) steps.push_back({e.time, e.file, e.count, attributes});
  // An empty boundary grid is left out: a zero-size Polyvertex grid only confuses readers.
  const bool with_boundary = !m_boundary_file.empty() && m_boundary_count > 0;
  XdmfGridEntry boundary{0.0, m_boundary_file, m_boundary_count, xdmfAttributes(boundaryFields())};
  const std::string text = xdmfSeries(steps, with_boundary ? &boundary : nullptr);

  const std::string path = joinPath(m_dir, kXdmfName);
  const std::string tmp = path + ".tmp";
  std::FILE* fp = std::fopen(tmp.c_str(), "wb");
  if (!fp)
    throw std::runtime_error("cannot create '" + tmp + "': " + std::strerror(errno));
  bool ok = std::fwrite(text.data(), 1, text.size(), fp) == text.size();
  ok = std::fflush(fp) == 0 && ok;
  ok = ::fsync(::fileno(fp)) == 0 && ok;
  int err = errno;
  ok = std::fclose(fp) == 0 && ok;
  if (!ok) {
    if (err == 0) err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write '" + tmp + "': " + std::strerror(err));
  }
  renameInto(tmp, path);
  syncDirectory(m_dir);
}

// ---- reading -----------------------------------------------------------------------------------

ParticleStore readStep(const std::string& path, double* time, long long* step) {
  ErrorSilencer quiet;
  H5In in(path);
  // The particle count from the first field, which every file holds (position).
  const StepField& first = kStepFields[0];
  static_assert(kStepFields[0].enabled == nullptr, "the first step field must be required");
  if (!in.hasDataset(first.name))
    throw std::runtime_error("HDF5 file '" + path + "': dataset /" + first.name + " is missing");
  hsize_t n = 0;
  withElementType(first.type, [&](auto zero) {
    using T = decltype(zero);
    in.read(first.name, h5::Type<T>::cls, h5::Type<T>::mem(), nullptr, 0, columns(first), &n);
  });

  ParticleStore s;
  s.resize(static_cast<std::size_t>(n));  // mass = 0
  std::iota(s.id.begin(), s.id.end(), 0u);  // where the file holds no ids
  for (auto& k : s.kind) k = kFluid;
  for (const StepField& f : kStepFields) {
    if (!in.hasDataset(f.name)) continue;
    withElementType(f.type, [&](auto zero) {
      using T = decltype(zero);
      const std::size_t c = std::size_t(f.components);
      std::vector<T> buf(std::size_t(n) * c);
      in.read(f.name, h5::Type<T>::cls, h5::Type<T>::mem(), buf.data(), n, columns(f));
      for (std::size_t j = 0; j < c; ++j)
        withStoreArray(s, f.store[j], [&](auto& v) {
          using S = typename std::decay_t<decltype(v)>::value_type;
          for (std::size_t k = 0; k < n; ++k) {
            const T x = buf[c * k + j];
            if constexpr (std::is_integral_v<T> && std::is_integral_v<S>) {
              if (x < 0 || uint64_t(x) > uint64_t(std::numeric_limits<S>::max()))
                throw std::runtime_error("HDF5 file '" + path + "': dataset /" + f.name +
                                         " holds an out-of-range value " + std::to_string(x));
            }
            v[k] = static_cast<S>(x);
          }
        });
    });
  }
  if (time) *time = in.numericAttribute<double>("time", H5T_FLOAT, H5T_NATIVE_DOUBLE);
  if (step)
    *step = static_cast<long long>(in.numericAttribute<int64_t>("step", H5T_INTEGER, H5T_NATIVE_INT64));
  return s;
}

std::string readAttribute(const std::string& path, const std::string& name) {
  ErrorSilencer quiet;
  H5In in(path);
  if (!in.hasAttribute(name)) return "";
  return in.stringAttribute(name);
}

}  // namespace sph
