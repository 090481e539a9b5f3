// HDF5 step files and the XDMF series: round trip, enabled fields, XDMF references, atomic
// writes, and error reporting.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "common.cuh"
#include "core/particle_store.h"
#include "core/scene_config.h"
#include "core/schema.h"
#include "io/hdf5_writer.h"
#include "io/step_fields.h"
#include "io/xdmf.h"

namespace fs = std::filesystem;
using namespace sph;

namespace {

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

RunMetadata testMeta() {
  RunMetadata m;
  m.version = "0.1.0-test";
  m.git_hash = "0123456789ab";
  m.scene_hash = "deadbeefcafef00d";
  m.scene_name = "dam_break";
  m.backend = "cpu";
  return m;
}

// nf fluid + nb boundary particles, kinds interleaved, ids a random permutation of 0..n-1.
ParticleStore randomStore(std::size_t nf, std::size_t nb, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  std::vector<uint32_t> kinds(nf, kFluid);
  kinds.insert(kinds.end(), nb, kBoundary);
  std::shuffle(kinds.begin(), kinds.end(), rng);
  ParticleStore s;
  for (uint32_t k : kinds) s.push(u(rng), u(rng), u(rng), u(rng), u(rng), u(rng), 0.01f, k);
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.rho[i] = 1000.0f + u(rng);
    s.p[i] = 1.0e4f * u(rng);
  }
  // values that only survive a bit-exact path
  if (s.size() > 3) {
    s.x[0] = -0.0f;
    s.vy[1] = 1.0e-42f;  // denormal
    s.p[2] = 3.4028235e38f;
  }
  std::vector<uint32_t> ids(s.size());
  std::iota(ids.begin(), ids.end(), 0u);
  std::shuffle(ids.begin(), ids.end(), rng);
  s.id = ids;
  return s;
}

// Indices of particles of one kind, ordered by id.
std::vector<std::size_t> byId(const ParticleStore& s, uint32_t kind) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.kind[i] == kind) idx.push_back(i);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return s.id[a] < s.id[b]; });
  return idx;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Small HDF5 inspection helpers for the tests (raw C API, independent of the code under test).
struct H5File {
  hid_t id;
  explicit H5File(const std::string& path) : id(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)) {}
  ~H5File() {
    if (id >= 0) H5Fclose(id);
  }
  bool has(const std::string& ds) const { return H5Lexists(id, ds.c_str(), H5P_DEFAULT) > 0; }
  std::vector<hsize_t> dims(const std::string& ds) const {
    hid_t d = H5Dopen2(id, ds.c_str(), H5P_DEFAULT);
    if (d < 0) return {};
    hid_t sp = H5Dget_space(d);
    int r = H5Sget_simple_extent_ndims(sp);
    std::vector<hsize_t> out(r > 0 ? r : 0);
    if (r > 0) H5Sget_simple_extent_dims(sp, out.data(), nullptr);
    H5Sclose(sp);
    H5Dclose(d);
    return out;
  }
  // size in bytes and class of a dataset's stored type
  std::pair<std::size_t, H5T_class_t> type(const std::string& ds) const {
    hid_t d = H5Dopen2(id, ds.c_str(), H5P_DEFAULT);
    hid_t t = H5Dget_type(d);
    auto r = std::make_pair(H5Tget_size(t), H5Tget_class(t));
    H5Tclose(t);
    H5Dclose(d);
    return r;
  }
  std::vector<int64_t> int64s(const std::string& ds) const {
    auto d = dims(ds);
    std::vector<int64_t> v(d.empty() ? 0 : d[0]);
    hid_t h = H5Dopen2(id, ds.c_str(), H5P_DEFAULT);
    if (!v.empty()) H5Dread(h, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dclose(h);
    return v;
  }
  bool hasAttr(const std::string& name) const { return H5Aexists(id, name.c_str()) > 0; }
  int64_t int64Attr(const std::string& name) const {
    int64_t v = -1;
    hid_t a = H5Aopen(id, name.c_str(), H5P_DEFAULT);
    H5Aread(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
    return v;
  }
};

std::vector<std::string> listDir(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// ---- a tiny XML scanner: elements with attributes and text, enough for our XDMF ----------------
struct XmlNode {
  std::string name;
  std::map<std::string, std::string> attrs;
  std::string text;
  std::vector<XmlNode> children;
  std::vector<const XmlNode*> all(const std::string& n) const {
    std::vector<const XmlNode*> out;
    for (const auto& c : children) {
      if (c.name == n) out.push_back(&c);
      auto sub = c.all(n);
      out.insert(out.end(), sub.begin(), sub.end());
    }
    return out;
  }
  const XmlNode* child(const std::string& n) const {
    for (const auto& c : children)
      if (c.name == n) return &c;
    return nullptr;
  }
};

// Parses elements; skips <?...?> and <!...>; throws on mismatched tags.
XmlNode parseXml(const std::string& s) {
  XmlNode root;
  std::vector<XmlNode*> stack{&root};
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] != '<') {
      std::size_t j = s.find('<', i);
      if (j == std::string::npos) j = s.size();
      stack.back()->text += s.substr(i, j - i);
      i = j;
      continue;
    }
    std::size_t j = s.find('>', i);
    if (j == std::string::npos) throw std::runtime_error("unterminated tag");
    std::string tag = s.substr(i + 1, j - i - 1);
    i = j + 1;
    if (tag.empty() || tag[0] == '?' || tag[0] == '!') continue;
    if (tag[0] == '/') {
      if (stack.size() < 2 || stack.back()->name != tag.substr(1))
        throw std::runtime_error("mismatched </" + tag.substr(1) + ">");
      stack.pop_back();
      continue;
    }
    bool self_close = tag.back() == '/';
    if (self_close) tag.pop_back();
    XmlNode node;
    std::size_t k = tag.find_first_of(" \t\n");
    node.name = tag.substr(0, k);
    while (k != std::string::npos && k < tag.size()) {
      std::size_t eq = tag.find('=', k);
      if (eq == std::string::npos) break;
      std::size_t a = tag.find_first_not_of(" \t\n", k);
      std::string key = tag.substr(a, eq - a);
      std::size_t q1 = tag.find('"', eq);
      std::size_t q2 = tag.find('"', q1 + 1);
      if (q1 == std::string::npos || q2 == std::string::npos) throw std::runtime_error("bad attr");
      node.attrs[key] = tag.substr(q1 + 1, q2 - q1 - 1);
      k = q2 + 1;
    }
    stack.back()->children.push_back(node);
    if (!self_close) stack.push_back(&stack.back()->children.back());
  }
  if (stack.size() != 1) throw std::runtime_error("unclosed element " + stack.back()->name);
  return root;
}

std::string trim(const std::string& s) {
  auto a = s.find_first_not_of(" \t\n\r");
  auto b = s.find_last_not_of(" \t\n\r");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

std::vector<hsize_t> parseDims(const std::string& d) {
  std::vector<hsize_t> out;
  std::istringstream is(d);
  unsigned long long v;
  while (is >> v) out.push_back(v);
  return out;
}

class Hdf5Output : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/sph_test_hdf5_XXXXXX";
    char* d = mkdtemp(tmpl);
    ASSERT_NE(d, nullptr);
    dir = d;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  std::string path(const std::string& name) const { return dir + "/" + name; }
  std::string dir;
};

}  // namespace

TEST_F(Hdf5Output, RoundTripFluidOrderedById) {
  const ParticleStore s = randomStore(257, 31, 12345);
  OutputWriter w(dir, testMeta(), OutputFields{});
  const double t = 0.1 + 0.2;  // not exactly representable in few digits
  const std::string file = w.writeStep(42, t, s);
  EXPECT_EQ(file, path("step_000042.h5"));
  ASSERT_TRUE(fs::exists(file));

  double rt = -1.0;
  long long rstep = -1;
  const ParticleStore r = readStep(file, &rt, &rstep);
  EXPECT_EQ(rt, t);
  EXPECT_EQ(rstep, 42);

  const auto idx = byId(s, kFluid);
  ASSERT_EQ(r.size(), idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const std::size_t i = idx[k];
    ASSERT_EQ(r.id[k], s.id[i]) << k;
    ASSERT_EQ(bits(r.x[k]), bits(s.x[i])) << k;
    ASSERT_EQ(bits(r.y[k]), bits(s.y[i])) << k;
    ASSERT_EQ(bits(r.z[k]), bits(s.z[i])) << k;
    ASSERT_EQ(bits(r.vx[k]), bits(s.vx[i])) << k;
    ASSERT_EQ(bits(r.vy[k]), bits(s.vy[i])) << k;
    ASSERT_EQ(bits(r.vz[k]), bits(s.vz[i])) << k;
    ASSERT_EQ(bits(r.rho[k]), bits(s.rho[i])) << k;
    ASSERT_EQ(bits(r.p[k]), bits(s.p[i])) << k;
    ASSERT_EQ(r.kind[k], kFluid);
    ASSERT_EQ(r.mass[k], 0.0f);
  }

  // metadata and units
  EXPECT_EQ(readAttribute(file, "version"), "0.1.0-test");
  EXPECT_EQ(readAttribute(file, "git_hash"), "0123456789ab");
  EXPECT_EQ(readAttribute(file, "scene_hash"), "deadbeefcafef00d");
  EXPECT_EQ(readAttribute(file, "scene"), "dam_break");
  EXPECT_EQ(readAttribute(file, "backend"), "cpu");
  EXPECT_EQ(readAttribute(file, "units/position"), "m");
  EXPECT_EQ(readAttribute(file, "units/velocity"), "m/s");
  EXPECT_EQ(readAttribute(file, "units/density"), "kg/m^3");
  EXPECT_EQ(readAttribute(file, "units/pressure"), "Pa");
  EXPECT_EQ(readAttribute(file, "units/id"), "1");
  EXPECT_EQ(readAttribute(file, "units/time"), "s");

  // on-disk layout: shapes, types, connectivity 0..N-1, particle count
  H5File h(file);
  ASSERT_GE(h.id, 0);
  const hsize_t n = idx.size();
  EXPECT_EQ(h.dims("/position"), (std::vector<hsize_t>{n, 3}));
  EXPECT_EQ(h.dims("/velocity"), (std::vector<hsize_t>{n, 3}));
  EXPECT_EQ(h.dims("/density"), (std::vector<hsize_t>{n}));
  EXPECT_EQ(h.dims("/pressure"), (std::vector<hsize_t>{n}));
  EXPECT_EQ(h.dims("/id"), (std::vector<hsize_t>{n}));
  EXPECT_EQ(h.type("/position"), std::make_pair(std::size_t{4}, H5T_FLOAT));
  EXPECT_EQ(h.type("/id"), std::make_pair(std::size_t{8}, H5T_INTEGER));
  EXPECT_EQ(h.type("/connectivity"), std::make_pair(std::size_t{8}, H5T_INTEGER));
  std::vector<int64_t> conn = h.int64s("/connectivity");
  std::vector<int64_t> expect(n);
  std::iota(expect.begin(), expect.end(), int64_t{0});
  EXPECT_EQ(conn, expect);
  EXPECT_EQ(h.int64Attr("particles"), static_cast<int64_t>(n));
  EXPECT_EQ(h.int64Attr("step"), 42);
}

TEST_F(Hdf5Output, OnlyEnabledFieldsWritten) {
  const ParticleStore s = randomStore(20, 5, 7);
  OutputFields f;
  f.pressure = false;
  OutputWriter w(dir, testMeta(), f);
  const std::string file = w.writeStep(1, 0.5, s);
  {
    H5File h(file);
    ASSERT_GE(h.id, 0);
    EXPECT_TRUE(h.has("/position"));
    EXPECT_TRUE(h.has("/connectivity"));
    EXPECT_TRUE(h.has("/velocity"));
    EXPECT_TRUE(h.has("/density"));
    EXPECT_TRUE(h.has("/id"));
    EXPECT_FALSE(h.has("/pressure"));
    EXPECT_FALSE(h.hasAttr("units/pressure"));
    EXPECT_TRUE(h.hasAttr("units/density"));
  }
  const ParticleStore r = readStep(file);
  ASSERT_EQ(r.size(), 20u);
  for (float v : r.p) EXPECT_EQ(v, 0.0f);
  EXPECT_EQ(slurp(path("series.xdmf")).find("pressure"), std::string::npos);

  // only the mandatory datasets
  OutputFields none;
  none.velocity = none.density = none.pressure = none.id = false;
  OutputWriter w2(dir, testMeta(), none);
  const std::string file2 = w2.writeStep(2, 1.0, s);
  H5File h2(file2);
  EXPECT_TRUE(h2.has("/position"));
  EXPECT_TRUE(h2.has("/connectivity"));
  for (const char* ds : {"/velocity", "/density", "/pressure", "/id"}) EXPECT_FALSE(h2.has(ds)) << ds;
}

// Every field of kStepFields (io/step_fields.h): a dataset of its name, shape, type and units,
// read back bitwise into the store arrays it names, and an XDMF attribute of its type; the file
// holds nothing else. Each store array holds values that no other array holds, so a component
// written from the wrong array, or a field the writer or the reader leaves out, fails by name.
TEST_F(Hdf5Output, EveryStepFieldRoundTripsThroughTheTable) {
  const std::size_t n = 23;
  ParticleStore s;
  s.resize(n);
  std::size_t f = 0;
  s.forEachField([&](const char*, auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    for (std::size_t i = 0; i < n; ++i) v[i] = T(1000 * (f + 1) + 3 * i + 1);
    if constexpr (std::is_floating_point_v<T>)
      for (auto& x : v) x += T(0.25);
    ++f;
  });
  for (std::size_t i = 0; i < n; ++i) {
    s.kind[i] = kFluid;
    s.id[i] = uint32_t((7 * i + 3) % n);  // a permutation: the file is ordered by id
  }
  // The raw bits of a store array, in the order `idx` (nullptr: as stored).
  auto bitsOf = [](const ParticleStore& st, const char* name, const std::vector<std::size_t>* idx) {
    std::vector<uint32_t> out;
    bool found = false;
    st.forEachField([&](const char* a, const auto& v) {
      if (std::strcmp(a, name) != 0) return;
      found = true;
      static_assert(sizeof(v[0]) == 4, "float32 and uint32 arrays");
      for (std::size_t k = 0; k < (idx ? idx->size() : v.size()); ++k) {
        uint32_t u;
        std::memcpy(&u, &v[idx ? (*idx)[k] : k], 4);
        out.push_back(u);
      }
    });
    EXPECT_TRUE(found) << "no store array " << name;
    return out;
  };

  OutputWriter w(dir, testMeta(), OutputFields{});
  const std::string file = w.writeStep(5, 0.5, s);
  const ParticleStore r = readStep(file);
  ASSERT_EQ(r.size(), n);
  const auto idx = byId(s, kFluid);
  std::map<std::string, std::string> units;  // before H5File holds the file open
  for (const StepField& sf : kStepFields)
    units[sf.name] = readAttribute(file, std::string("units/") + sf.name);
  H5File h(file);
  ASSERT_GE(h.id, 0);
  std::vector<std::string> names, xdmf_expected;
  for (const StepField& sf : kStepFields) {
    SCOPED_TRACE(sf.name);
    names.push_back(sf.name);
    const std::string ds = std::string("/") + sf.name;
    const auto comps = hsize_t(sf.components);
    const std::vector<hsize_t> shape = comps > 1 ? std::vector<hsize_t>{n, comps}
                                                 : std::vector<hsize_t>{n};
    EXPECT_EQ(h.dims(ds), shape);
    hid_t d = H5Dopen2(h.id, ds.c_str(), H5P_DEFAULT);
    hid_t t = H5Dget_type(d);
    EXPECT_GT(H5Tequal(t, sf.type == StepFieldType::Int64 ? H5T_STD_I64LE : H5T_IEEE_F32LE), 0);
    H5Tclose(t);
    H5Dclose(d);
    EXPECT_EQ(units[sf.name], sf.units);
    for (int c = 0; c < sf.components; ++c) {
      EXPECT_EQ(bitsOf(r, sf.store[c], nullptr), bitsOf(s, sf.store[c], &idx)) << sf.store[c];
      // and the file holds the store's value (ids widened to int64)
      const std::vector<uint32_t> want = bitsOf(s, sf.store[c], &idx);
      std::vector<int64_t> raw(n * comps);
      d = H5Dopen2(h.id, ds.c_str(), H5P_DEFAULT);
      if (sf.type == StepFieldType::Int64) {
        H5Dread(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data());
        for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(raw[k * comps + c], int64_t(want[k])) << k;
      } else {
        std::vector<float> fl(n * comps);
        H5Dread(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, fl.data());
        for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(bits(fl[k * comps + c]), want[k]) << k;
      }
      H5Dclose(d);
    }
    if (sf.enabled) xdmf_expected.push_back(sf.name);  // position is the geometry
  }
  H5G_info_t info{};
  H5Gget_info(h.id, &info);
  EXPECT_EQ(info.nlinks, std::size(kStepFields) + 1);  // and /connectivity
  // No store array is written twice (a component named twice would round-trip unnoticed).
  std::vector<std::string> arrays;
  for (const StepField& sf : kStepFields)
    for (int c = 0; c < sf.components; ++c) arrays.push_back(sf.store[c]);
  std::sort(arrays.begin(), arrays.end());
  EXPECT_EQ(std::adjacent_find(arrays.begin(), arrays.end()), arrays.end());

  // The XDMF attributes: the fields, in table order, with their type.
  const XmlNode doc = parseXml(slurp(path("series.xdmf")));
  std::vector<std::string> xdmf_names;
  for (const XmlNode* a : doc.all("Attribute")) {
    const std::string name = a->attrs.at("Name");
    xdmf_names.push_back(name);
    const StepField* sf = nullptr;
    for (const StepField& x : kStepFields)
      if (name == x.name) sf = &x;
    ASSERT_NE(sf, nullptr) << name;
    EXPECT_EQ(a->attrs.at("AttributeType"), sf->components == 3 ? "Vector" : "Scalar") << name;
    const XmlNode* item = a->child("DataItem");
    ASSERT_NE(item, nullptr) << name;
    EXPECT_EQ(item->attrs.at("NumberType"), sf->type == StepFieldType::Int64 ? "Int" : "Float");
    EXPECT_EQ(item->attrs.at("Precision"), sf->type == StepFieldType::Int64 ? "8" : "4");
  }
  EXPECT_EQ(xdmf_names, xdmf_expected);

  // The scene's output.fields choices and default are the table's fields.
  const schema::Key* key = schema::findKey("output", "fields");
  ASSERT_NE(key, nullptr);
  EXPECT_EQ(key->allowed, names);
  EXPECT_EQ(SceneConfig{}.fields, names);
}

TEST_F(Hdf5Output, XdmfSeriesReferencesExistingDatasets) {
  const ParticleStore a = randomStore(50, 12, 1);
  const ParticleStore b = randomStore(40, 12, 2);
  OutputWriter w(dir, testMeta(), OutputFields{});
  w.writeBoundary(a);
  const double t0 = 0.0, t1 = 1.0 / 3.0;
  w.writeStep(0, t0, a);
  w.writeStep(10, t1, b);

  const XmlNode doc = parseXml(slurp(path("series.xdmf")));
  const XmlNode* xdmf = doc.child("Xdmf");
  ASSERT_NE(xdmf, nullptr);
  EXPECT_EQ(xdmf->attrs.at("Version"), "3.0");
  const XmlNode* domain = xdmf->child("Domain");
  ASSERT_NE(domain, nullptr);

  // One temporal collection of two spatial collections (one per step, holding the time), each
  // with the step's fluid grid and the static boundary grid: the layout all of ParaView's XDMF
  // readers open whole (a boundary grid beside the temporal collection is dropped by Xdmf3).
  std::vector<const XmlNode*> top;
  for (const auto& g : domain->children)
    if (g.name == "Grid") top.push_back(&g);
  ASSERT_EQ(top.size(), 1u);
  const XmlNode* temporal = top[0];
  EXPECT_EQ(temporal->attrs.at("GridType"), "Collection");
  EXPECT_EQ(temporal->attrs.at("CollectionType"), "Temporal");
  EXPECT_EQ(temporal->child("Time"), nullptr);

  std::vector<const XmlNode*> steps;
  for (const auto& g : temporal->children)
    if (g.name == "Grid") steps.push_back(&g);
  ASSERT_EQ(steps.size(), 2u);
  const double times[2] = {t0, t1};
  const std::size_t counts[2] = {50, 40};
  const char* step_names[2] = {"step_000000", "step_000010"};

  std::vector<const XmlNode*> grids;  // fluid 0, boundary 0, fluid 1, boundary 1
  std::vector<std::size_t> grid_counts;
  std::vector<bool> is_fluid;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const XmlNode& st = *steps[k];
    EXPECT_EQ(st.attrs.at("Name"), step_names[k]);
    EXPECT_EQ(st.attrs.at("GridType"), "Collection");
    EXPECT_EQ(st.attrs.at("CollectionType"), "Spatial");
    const XmlNode* time = st.child("Time");
    ASSERT_NE(time, nullptr);
    EXPECT_EQ(std::strtod(time->attrs.at("Value").c_str(), nullptr), times[k]);  // round-trips
    std::vector<std::string> names;
    for (const auto& g : st.children) {
      if (g.name != "Grid") continue;
      names.push_back(g.attrs.at("Name"));
      grids.push_back(&g);
      is_fluid.push_back(names.back() == "fluid");
      grid_counts.push_back(names.back() == "fluid" ? counts[k] : 12);
    }
    EXPECT_EQ(names, (std::vector<std::string>{"fluid", "boundary"}));
  }
  ASSERT_EQ(grids.size(), 4u);
  for (std::size_t g = 0; g < grids.size(); ++g) {
    const XmlNode& grid = *grids[g];
    EXPECT_EQ(grid.attrs.at("GridType"), "Uniform");
    EXPECT_EQ(grid.child("Time"), nullptr);  // the collection's time holds for both
    const XmlNode* topo = grid.child("Topology");
    ASSERT_NE(topo, nullptr);
    EXPECT_EQ(topo->attrs.at("TopologyType"), "Polyvertex");
    EXPECT_EQ(topo->attrs.at("NodesPerElement"), "1");
    EXPECT_EQ(topo->attrs.at("NumberOfElements"), std::to_string(grid_counts[g]));
    const XmlNode* geom = grid.child("Geometry");
    ASSERT_NE(geom, nullptr);
    EXPECT_EQ(geom->attrs.at("GeometryType"), "XYZ");

    std::map<std::string, std::string> attr_types;
    for (const auto& c : grid.children)
      if (c.name == "Attribute") attr_types[c.attrs.at("Name")] = c.attrs.at("AttributeType");
    if (is_fluid[g]) {
      EXPECT_EQ(attr_types, (std::map<std::string, std::string>{{"velocity", "Vector"},
                                                                 {"density", "Scalar"},
                                                                 {"pressure", "Scalar"},
                                                                 {"id", "Scalar"}}));
    } else {
      EXPECT_EQ(attr_types, (std::map<std::string, std::string>{{"id", "Scalar"}}));
    }

    const auto items = grid.all("DataItem");
    EXPECT_EQ(items.size(), 2 + attr_types.size());
    for (const XmlNode* item : items) {
      EXPECT_EQ(item->attrs.at("Format"), "HDF");
      const std::string ref = trim(item->text);
      ASSERT_EQ(ref.rfind("./", 0), 0u) << ref;
      const auto colon = ref.find(':');
      ASSERT_NE(colon, std::string::npos) << ref;
      const std::string file = dir + "/" + ref.substr(2, colon - 2);
      const std::string ds = ref.substr(colon + 1);
      ASSERT_TRUE(fs::exists(file)) << ref;
      H5File h(file);
      ASSERT_GE(h.id, 0) << ref;
      ASSERT_TRUE(h.has(ds)) << ref;
      const auto dims = parseDims(item->attrs.at("Dimensions"));
      EXPECT_EQ(h.dims(ds), dims) << ref;
      EXPECT_EQ(dims.at(0), grid_counts[g]) << ref;
      const auto type = h.type(ds);
      EXPECT_EQ(std::to_string(type.first), item->attrs.at("Precision")) << ref;
      EXPECT_EQ(type.second == H5T_FLOAT ? "Float" : "Int", item->attrs.at("NumberType")) << ref;
    }
  }
  // the step grids point at their own files, the boundary grids at boundary.h5
  EXPECT_NE(slurp(path("series.xdmf")).find("./step_000010.h5:/connectivity"), std::string::npos);
  for (std::size_t g = 0; g < grids.size(); ++g) {
    const std::string want = is_fluid[g] ? std::string("./") + step_names[g / 2] + ".h5:/position"
                                         : std::string("./boundary.h5:/position");
    EXPECT_EQ(trim(grids[g]->child("Geometry")->child("DataItem")->text), want);
  }
}

TEST_F(Hdf5Output, NoTmpLeftAndStaleTmpIgnored) {
  // leftovers of a "crashed" run: garbage under the temporary names
  { std::ofstream(path("step_000000.h5.tmp")) << "half-written garbage"; }
  { std::ofstream(path("series.xdmf.tmp")) << "<Xdmf"; }
  const ParticleStore s = randomStore(30, 4, 3);
  OutputWriter w(dir, testMeta(), OutputFields{});
  w.writeStep(0, 0.0, s);
  w.writeBoundary(s);
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"boundary.h5", "series.xdmf", "step_000000.h5"}));
  EXPECT_EQ(readStep(path("step_000000.h5")).size(), 30u);

  // writing the same step again replaces file and XDMF entry
  const ParticleStore s2 = randomStore(25, 4, 4);
  w.writeStep(0, 0.0, s2);
  EXPECT_EQ(readStep(path("step_000000.h5")).size(), 25u);
  const std::string x = slurp(path("series.xdmf"));
  EXPECT_EQ(x.find("step_000000.h5:/position"), x.rfind("step_000000.h5:/position"));
  for (const auto& n : listDir(dir)) EXPECT_EQ(n.find(".tmp"), std::string::npos) << n;
}

TEST_F(Hdf5Output, BoundaryFileHoldsBoundaryParticles) {
  const ParticleStore s = randomStore(30, 9, 5);
  OutputWriter w(dir, testMeta(), OutputFields{});
  const std::string file = w.writeBoundary(s);
  EXPECT_EQ(file, path("boundary.h5"));
  const ParticleStore r = readStep(file);
  const auto idx = byId(s, kBoundary);
  ASSERT_EQ(r.size(), idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    EXPECT_EQ(r.id[k], s.id[idx[k]]);
    EXPECT_EQ(bits(r.x[k]), bits(s.x[idx[k]]));
    EXPECT_EQ(bits(r.z[k]), bits(s.z[idx[k]]));
  }
  H5File h(file);
  EXPECT_TRUE(h.has("/connectivity"));
  EXPECT_FALSE(h.has("/velocity"));
  EXPECT_FALSE(h.hasAttr("time"));
}

TEST_F(Hdf5Output, ReadStepMissingFileThrowsWithPath) {
  const std::string missing = path("no_such_step.h5");
  try {
    readStep(missing);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  EXPECT_THROW(readAttribute(missing, "version"), std::runtime_error);
}

TEST_F(Hdf5Output, ReadStepRejectsBadFiles) {
  auto make = [&](const std::string& name, const char* ds, std::vector<hsize_t> dims) {
    const std::string f = path(name);
    hid_t file = H5Fcreate(f.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (ds) {
      hid_t sp = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
      hid_t d = H5Dcreate2(file, ds, H5T_IEEE_F32LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      std::vector<float> zeros(dims[0] * (dims.size() > 1 ? dims[1] : 1));
      H5Dwrite(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
      H5Dclose(d);
      H5Sclose(sp);
    }
    H5Fclose(file);
    return f;
  };
  auto expectThrowNaming = [](const std::string& f) {
    try {
      readStep(f);
      ADD_FAILURE() << "no exception for " << f;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  };
  expectThrowNaming(make("no_position.h5", nullptr, {}));
  expectThrowNaming(make("position_2d.h5", "/position", {10, 2}));
  expectThrowNaming(make("position_1d.h5", "/position", {10}));
  {  // velocity with a different particle count
    const std::string f = make("velocity_mismatch.h5", "/position", {10, 3});
    hid_t file = H5Fopen(f.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hsize_t dims[2] = {9, 3};
    hid_t sp = H5Screate_simple(2, dims, nullptr);
    hid_t d = H5Dcreate2(file, "/velocity", H5T_IEEE_F32LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dclose(d);
    H5Sclose(sp);
    H5Fclose(file);
    expectThrowNaming(f);
  }
  {  // not an HDF5 file
    const std::string f = path("garbage.h5");
    std::ofstream(f) << "not hdf5";
    expectThrowNaming(f);
  }
  // a step file without time/step attributes: asking for them fails, not asking is fine
  const std::string f = make("no_attrs.h5", "/position", {4, 3});
  EXPECT_EQ(readStep(f).size(), 4u);
  double t = 0;
  EXPECT_THROW(readStep(f, &t), std::runtime_error);
}

TEST_F(Hdf5Output, ReadAttributeAbsentIsEmpty) {
  const ParticleStore s = randomStore(5, 1, 6);
  OutputWriter w(dir, testMeta(), OutputFields{});
  const std::string file = w.writeStep(3, 0.25, s);
  EXPECT_EQ(readAttribute(file, "no_such_attribute"), "");
  EXPECT_EQ(readAttribute(file, "backend"), "cpu");
}

TEST_F(Hdf5Output, WriteFailureThrowsNamingFile) {
  const std::string sub = path("gone");
  fs::create_directory(sub);
  OutputWriter w(sub, testMeta(), OutputFields{});
  fs::remove(sub);
  try {
    w.writeStep(7, 0.0, randomStore(5, 1, 8));
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(sub + "/step_000007.h5"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OutputWriter(path("missing_dir"), testMeta(), OutputFields{}), std::runtime_error);
}

TEST(Xdmf, TimesRoundTripAndPathsRelative) {
  XdmfGridEntry e{0.1, "step_000001.h5", 3, {{"velocity", 3, false}, {"density", 1, false}}};
  const std::string x = xdmfSeries({e}, nullptr);
  EXPECT_NE(x.find("<Time Value=\"0.10000000000000001\"/>"), std::string::npos) << x;
  EXPECT_NE(x.find(">./step_000001.h5:/position<"), std::string::npos) << x;
  EXPECT_NE(x.find("CollectionType=\"Temporal\""), std::string::npos) << x;
  EXPECT_EQ(x.find("boundary"), std::string::npos) << x;
  EXPECT_NO_THROW(parseXml(x));
  EXPECT_THROW(xdmfSeries({XdmfGridEntry{std::nan(""), "a.h5", 1, {}}}, nullptr),
               std::invalid_argument);
  // Without a boundary each step's spatial collection holds the fluid grid alone.
  const XmlNode d = parseXml(x);
  const auto grids = d.all("Grid");
  ASSERT_EQ(grids.size(), 3u);  // temporal, spatial, fluid
  EXPECT_EQ(grids[1]->attrs.at("CollectionType"), "Spatial");
  EXPECT_EQ(grids[2]->attrs.at("Name"), "fluid");
  // Without steps the boundary is one static uniform grid.
  const XdmfGridEntry b{0.0, "boundary.h5", 7, {{"id", 1, true}}};
  const XmlNode only = parseXml(xdmfSeries({}, &b));
  const auto bg = only.all("Grid");
  ASSERT_EQ(bg.size(), 1u);
  EXPECT_EQ(bg[0]->attrs.at("Name"), "boundary");
  EXPECT_EQ(bg[0]->attrs.at("GridType"), "Uniform");
  EXPECT_EQ(bg[0]->child("Time"), nullptr);
}
