// Restart checkpoints: bitwise round trip, checksum and truncation errors naming the dataset or
// the file, latest/prune.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <stdlib.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "common.cuh"
#include "core/particle_store.h"
#include "io/checkpoint.h"

namespace fs = std::filesystem;
using namespace sph;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "sph_ckpt_XXXXXX").string();
    path = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

CheckpointState sampleState(std::size_t n) {
  CheckpointState st;
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (std::size_t i = 0; i < n; ++i)
    st.particles.push(u(rng), u(rng), u(rng), u(rng), u(rng), u(rng), 0.01f + u(rng) * 1e-3f,
                      i % 3 == 0 ? kBoundary : kFluid);
  for (std::size_t i = 0; i < n; ++i) {
    st.particles.rho[i] = 1000.0f + u(rng);
    st.particles.p[i] = 50.0f * u(rng);
    st.particles.id[i] = uint32_t(n - 1 - i);  // not in creation order
  }
  st.particles.x[1] = -0.0f;  // bitwise, not just ==
  st.particles.y[2] = 1e-40f;  // subnormal
  st.time = 0.1234567890123;
  st.dt = 5.9e-4;
  st.dt_limit = 7.25e-4;
  st.step = 1234;
  st.outputs = 7;
  st.next_output = 0.14;
  st.scene_toml = "[scene]\nname = \"t\"\n";
  st.scene_hash = "0123456789abcdef";
  return st;
}

template <typename T>
bool sameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

std::string errorOf(const std::string& path) {
  try {
    readCheckpoint(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

// File offset of a contiguous dataset's raw data.
haddr_t datasetOffset(const std::string& path, const std::string& ds) {
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t d = H5Dopen2(f, ds.c_str(), H5P_DEFAULT);
  haddr_t off = H5Dget_offset(d);
  H5Dclose(d);
  H5Fclose(f);
  return off;
}

}  // namespace

TEST(Checkpoint, RoundTripIsBitwise) {
  TempDir dir;
  const CheckpointState st = sampleState(1000);
  const std::string path = dir.file(checkpointName(st.step));
  writeCheckpoint(path, st);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const CheckpointState r = readCheckpoint(path);
  const ParticleStore &a = st.particles, &b = r.particles;
  EXPECT_TRUE(sameBits(a.x, b.x));
  EXPECT_TRUE(sameBits(a.y, b.y));
  EXPECT_TRUE(sameBits(a.z, b.z));
  EXPECT_TRUE(sameBits(a.vx, b.vx));
  EXPECT_TRUE(sameBits(a.vy, b.vy));
  EXPECT_TRUE(sameBits(a.vz, b.vz));
  EXPECT_TRUE(sameBits(a.rho, b.rho));
  EXPECT_TRUE(sameBits(a.p, b.p));
  EXPECT_TRUE(sameBits(a.mass, b.mass));
  EXPECT_TRUE(sameBits(a.id, b.id));
  EXPECT_TRUE(sameBits(a.kind, b.kind));
  EXPECT_EQ(std::memcmp(&st.time, &r.time, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&st.dt, &r.dt, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&st.dt_limit, &r.dt_limit, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&st.next_output, &r.next_output, sizeof(double)), 0);
  EXPECT_EQ(r.step, st.step);
  EXPECT_EQ(r.outputs, st.outputs);
  EXPECT_EQ(r.scene_toml, st.scene_toml);
  EXPECT_EQ(r.scene_hash, st.scene_hash);
}

// Every ParticleStore field is a dataset of its own name and type and comes back bitwise: each
// field holds values that no other field and no default holds, so a field the checkpoint skipped,
// swapped or left at its default fails here by name.
TEST(Checkpoint, EveryStoreFieldRoundTripsUnderItsName) {
  // A member added to the store without a place in forEachField changes its size.
  static_assert(sizeof(ParticleStore) == ParticleStore::kNumFields * sizeof(std::vector<float>),
                "a ParticleStore member is missing from forEachField (and kNumFields)");
  TempDir dir;
  CheckpointState st;
  const std::size_t n = 37;
  st.particles.resize(n);
  std::vector<std::string> names;
  st.particles.forEachField([&](const char* name, auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    const std::size_t f = names.size();
    for (std::size_t i = 0; i < n; ++i) v[i] = T(1000 * (f + 1) + 3 * i + 1);  // never 0
    if constexpr (std::is_floating_point_v<T>) v[f] = T(0.25 + double(f));  // a fraction too
    names.push_back(name);
  });
  ASSERT_EQ(names.size(), std::size_t(ParticleStore::kNumFields));
  for (std::size_t a = 0; a < names.size(); ++a)
    for (std::size_t b = a + 1; b < names.size(); ++b) EXPECT_NE(names[a], names[b]);
  st.scene_toml = "x";
  const std::string path = dir.file("checkpoint_00000001.h5");
  writeCheckpoint(path, st);
  const CheckpointState r = readCheckpoint(path);
  ASSERT_EQ(r.particles.size(), n);
  std::size_t compared = 0;
  st.particles.forEachField([&](const char* name, const auto& v) {
    r.particles.forEachField([&](const char* rname, const auto& w) {
      if (std::strcmp(name, rname) != 0) return;
      if constexpr (std::is_same_v<decltype(v), decltype(w)>) {
        EXPECT_TRUE(sameBits(v, w)) << "field " << name;
        ++compared;
      } else {
        ADD_FAILURE() << "field " << name << " changed its type";
      }
    });
  });
  EXPECT_EQ(compared, std::size_t(ParticleStore::kNumFields));

  // On disk: the datasets are the fields (float32 / uint32, little-endian) and the scene text.
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  H5G_info_t info{};
  H5Gget_info(f, &info);
  EXPECT_EQ(info.nlinks, hsize_t(ParticleStore::kNumFields) + 2);  // + scene text, emitter layers
  st.particles.forEachField([&](const char* name, const auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    ASSERT_GE(d, 0) << name;
    hid_t t = H5Dget_type(d);
    EXPECT_GT(H5Tequal(t, std::is_same_v<T, float> ? H5T_IEEE_F32LE : H5T_STD_U32LE), 0) << name;
    H5Tclose(t);
    H5Dclose(d);
  });
  H5Fclose(f);
}

TEST(Checkpoint, EmptyStoreRoundTrips) {
  TempDir dir;
  CheckpointState st;
  st.step = 3;
  writeCheckpoint(dir.file("c.h5"), st);
  EXPECT_EQ(readCheckpoint(dir.file("c.h5")).particles.size(), 0u);
}

TEST(Checkpoint, CorruptedByteNamesTheDataset) {
  TempDir dir;
  const std::string path = dir.file("checkpoint_00000001.h5");
  writeCheckpoint(path, sampleState(500));
  const haddr_t off = datasetOffset(path, "/vy");
  ASSERT_NE(off, HADDR_UNDEF);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(std::streamoff(off + 37));
    char c = 0;
    f.read(&c, 1);
    c ^= 0x10;
    f.seekp(std::streamoff(off + 37));
    f.write(&c, 1);
  }
  // First line of defence: the whole-file checksum in the trailer, before HDF5 parses anything.
  const std::string msg = errorOf(path);
  EXPECT_NE(msg.find("whole-file checksum"), std::string::npos) << msg;
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  // Second: with the trailer made to match the damaged bytes, the dataset's own checksum
  // still catches it and names the dataset.
  std::vector<char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ASSERT_GT(bytes.size(), 24u);
  const std::size_t n = bytes.size() - 24;
  uint64_t sum = fnv1a64(bytes.data(), n);
  for (int k = 0; k < 8; ++k) bytes[n + 16 + k] = char(sum >> (8 * k));
  std::string msg2;
  try {
    readCheckpointBytes(bytes.data(), bytes.size(), path);
  } catch (const std::exception& e) {
    msg2 = e.what();
  }
  EXPECT_NE(msg2.find("/vy"), std::string::npos) << msg2;
  EXPECT_NE(msg2.find("checksum mismatch"), std::string::npos) << msg2;
}

TEST(Checkpoint, TruncatedOrMissingFileNamesTheFile) {
  TempDir dir;
  const std::string path = dir.file("checkpoint_00000002.h5");
  writeCheckpoint(path, sampleState(2000));
  for (auto size : {std::uintmax_t(1000), fs::file_size(path) - 100}) {
    const std::string cut = dir.file("cut_" + std::to_string(size) + ".h5");
    fs::copy_file(path, cut);
    fs::resize_file(cut, size);
    const std::string msg = errorOf(cut);
    EXPECT_FALSE(msg.empty()) << "size " << size;
    EXPECT_NE(msg.find(cut), std::string::npos) << msg;
  }
  const std::string msg = errorOf(dir.file("nope.h5"));
  EXPECT_NE(msg.find("nope.h5"), std::string::npos) << msg;
  // A step file (or any other HDF5 file) is not a checkpoint.
  hid_t f = H5Fcreate(dir.file("other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Fclose(f);
  EXPECT_NE(errorOf(dir.file("other.h5")).find("not an sph checkpoint"), std::string::npos);
}

TEST(Checkpoint, LatestAndPrune) {
  TempDir dir;
  EXPECT_EQ(latestCheckpoint(dir.path.string()), "");
  CheckpointState st = sampleState(10);
  for (long long s : {5LL, 120LL, 30LL, 100000000LL, 7LL}) {
    st.step = s;
    writeCheckpoint(dir.file(checkpointName(s)), st);
  }
  std::ofstream(dir.file("checkpoint_00000999.h5.tmp")) << "x";  // ignored
  std::ofstream(dir.file("checkpoint_abc.h5")) << "x";           // ignored
  EXPECT_EQ(checkpointName(42), "checkpoint_00000042.h5");
  EXPECT_EQ(latestCheckpoint(dir.path.string()), dir.file("checkpoint_100000000.h5"));
  pruneCheckpoints(dir.path.string(), 2);
  EXPECT_EQ(listCheckpoints(dir.path.string()), (std::vector<long long>{120, 100000000LL}));
  EXPECT_TRUE(fs::exists(dir.file("checkpoint_abc.h5")));
  pruneCheckpoints(dir.path.string(), 1);
  EXPECT_EQ(listCheckpoints(dir.path.string()), (std::vector<long long>{100000000LL}));
  EXPECT_EQ(readCheckpoint(latestCheckpoint(dir.path.string())).step, 100000000LL);
}

TEST(Checkpoint, Fnv1a64KnownValues) {
  EXPECT_EQ(fnv1a64("", 0), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv1a64("a", 1), 0xaf63dc4c8601ec8cull);
}

// Format 4: the scene text is a dataset, so scenes far beyond HDF5's 64 KiB attribute limit
// (a few hundred [[probe]] or [[fluid]] tables) checkpoint and restore bitwise.
TEST(Checkpoint, LargeSceneTextRoundTrips) {
  TempDir dir;
  CheckpointState st = sampleState(50);
  st.scene_toml.clear();
  for (int i = 0; i < 6000; ++i)
    st.scene_toml += "[[probe]]\nname = \"p" + std::to_string(i) + "\"\nposition = [0.1, 0.2, 0.3]\n";
  ASSERT_GT(st.scene_toml.size(), std::size_t(256) << 10);
  st.start_kinetic = 1.25;
  st.start_potential = -3.5e3;
  const std::string path = dir.file("checkpoint_00000001.h5");
  writeCheckpoint(path, st);
  const CheckpointState r = readCheckpoint(path);
  EXPECT_EQ(r.scene_toml, st.scene_toml);
  EXPECT_EQ(r.start_kinetic, 1.25);
  EXPECT_EQ(r.start_potential, -3.5e3);
  // Unknown start energies stay unknown.
  CheckpointState u = sampleState(5);
  writeCheckpoint(dir.file("u.h5"), u);
  EXPECT_TRUE(std::isnan(readCheckpoint(dir.file("u.h5")).start_kinetic));
}

// Format 5: the emitter state of an open scene round-trips, and is covered by the checksums.
TEST(Checkpoint, EmitterStateRoundTripsAndIsChecksummed) {
  TempDir dir;
  CheckpointState st = sampleState(40);
  st.emitter_layers = {17, 0, 123456789012LL};
  st.next_id = 4000000000LL;
  st.emitted = 987654321LL;
  st.removed = 4242;
  const std::string path = dir.file("e.h5");
  writeCheckpoint(path, st);
  const CheckpointState r = readCheckpoint(path);
  EXPECT_EQ(r.emitter_layers, st.emitter_layers);
  EXPECT_EQ(r.next_id, st.next_id);
  EXPECT_EQ(r.emitted, st.emitted);
  EXPECT_EQ(r.removed, st.removed);
  // A changed counter (with the file's own checksums made to match) is caught by the counters'
  // checksum: flip "removed" in place through HDF5 and re-seal the trailer.
  {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    hid_t a = H5Aopen(f, "removed", H5P_DEFAULT);
    const int64_t other = 4243;
    H5Awrite(a, H5T_NATIVE_INT64, &other);
    H5Aclose(a);
    H5Fclose(f);
  }
  std::vector<char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // Re-seal: the trailer for the bytes before the old trailer (if HDF5 kept it), so that only the
  // counters' own checksum can catch the change.
  const char magic[8] = {'S', 'P', 'H', 'C', 'K', 'S', 'U', 'M'};
  std::size_t at = bytes.size();
  for (std::size_t k = 0; k + 8 <= bytes.size(); ++k)
    if (std::memcmp(&bytes[k], magic, 8) == 0) at = k;
  bytes.resize(at);
  const uint64_t n = bytes.size(), sum = fnv1a64(bytes.data(), bytes.size());
  bytes.insert(bytes.end(), magic, magic + 8);
  for (uint64_t x : {n, sum})
    for (int k = 0; k < 8; ++k) bytes.push_back(char(x >> (8 * k)));
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  const std::string msg = errorOf(path);
  EXPECT_NE(msg.find("checksum mismatch in the step counters"), std::string::npos) << msg;
}

// Format 4 (before emitters) is still read: a state with nothing emitted or removed.
TEST(Checkpoint, Format4IsReadAsNothingEmitted) {
  TempDir dir;
  const CheckpointState st = sampleState(30);
  const std::string path = dir.file("v4.h5");
  writeCheckpoint(path, st, 4);
  {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    EXPECT_EQ(H5Lexists(f, "emitter_layers", H5P_DEFAULT), 0);
    EXPECT_EQ(H5Aexists(f, "removed"), 0);
    int64_t v = 0;
    hid_t a = H5Aopen(f, "format_version", H5P_DEFAULT);
    H5Aread(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
    EXPECT_EQ(v, 4);
    H5Fclose(f);
  }
  const CheckpointState r = readCheckpoint(path);
  EXPECT_TRUE(r.emitter_layers.empty());
  EXPECT_EQ(r.next_id, -1);
  EXPECT_EQ(r.emitted, 0);
  EXPECT_EQ(r.removed, 0);
  EXPECT_EQ(r.step, st.step);
  ASSERT_EQ(r.particles.size(), st.particles.size());
  EXPECT_EQ(r.particles.id, st.particles.id);
  CheckpointState with = st;
  with.removed = 1;
  EXPECT_THROW(writeCheckpoint(dir.file("bad.h5"), with, 4), std::invalid_argument);
}

// A checkpoint of an older format (3: the scene text as an attribute) is refused with its
// version named, whatever else it holds.
TEST(Checkpoint, Format3IsRefusedWithItsVersion) {
  TempDir dir;
  const std::string path = dir.file("checkpoint_00000003.h5");
  {
    hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t sp = H5Screate(H5S_SCALAR);
    hid_t t = H5Tcopy(H5T_C_S1);
    const char* fmt = "sph-checkpoint";
    H5Tset_size(t, std::strlen(fmt) + 1);
    hid_t a = H5Acreate2(f, "format", t, sp, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, fmt);
    H5Aclose(a);
    const int64_t v = 3;
    a = H5Acreate2(f, "format_version", H5T_STD_I64LE, sp, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
    H5Tclose(t);
    H5Sclose(sp);
    H5Fclose(f);
  }
  std::vector<char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const uint64_t n = bytes.size(), sum = fnv1a64(bytes.data(), bytes.size());
  const char magic[8] = {'S', 'P', 'H', 'C', 'K', 'S', 'U', 'M'};
  bytes.insert(bytes.end(), magic, magic + 8);
  for (uint64_t x : {n, sum})
    for (int k = 0; k < 8; ++k) bytes.push_back(char(x >> (8 * k)));
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  const std::string msg = errorOf(path);
  EXPECT_NE(msg.find("unsupported checkpoint format version 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("reads versions 4 to 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
}
