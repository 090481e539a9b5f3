// The scene schema table; see schema.h. The defaults are those of SceneConfig's initialisers
// (read back through the getters), so the struct and the table cannot disagree.
#include "core/schema.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>

namespace sph::schema {

// ---- ranges ------------------------------------------------------------------------------------

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  if (has_lo && !(lo_inclusive ? v >= lo : v > lo)) return false;
  if (has_hi && !(hi_inclusive ? v <= hi : v < hi)) return false;
  return true;
}

std::string Range::text() const {
  if (!any()) return "";
  std::string s = has_lo ? (lo_inclusive ? "[" : "(") + fmt::format("{}", lo) : "(-inf";
  s += ", ";
  s += has_hi ? fmt::format("{}", hi) + (hi_inclusive ? "]" : ")") : "inf)";
  return s;
}

Range closed(double lo, double hi) { return Range{true, true, lo, true, true, hi}; }
Range openClosed(double lo, double hi) { return Range{true, false, lo, true, true, hi}; }
Range closedOpen(double lo, double hi) { return Range{true, true, lo, true, false, hi}; }
Range atLeast(double lo) { return Range{true, true, lo, false, true, 0.0}; }

// ---- setters and getters -----------------------------------------------------------------------

namespace {

template <double SceneConfig::*M>
void setD(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.number;
}
template <double SceneConfig::*M>
Value getD(const SceneConfig& c, std::size_t) {
  Value v;
  v.number = c.*M;
  return v;
}

template <int SceneConfig::*M>
void setI(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = static_cast<int>(v.integer);
}
template <int SceneConfig::*M>
Value getI(const SceneConfig& c, std::size_t) {
  Value v;
  v.integer = c.*M;
  return v;
}

template <long long SceneConfig::*M>
void setL(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.integer;
}
template <long long SceneConfig::*M>
Value getL(const SceneConfig& c, std::size_t) {
  Value v;
  v.integer = c.*M;
  return v;
}

template <bool SceneConfig::*M>
void setB(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.boolean;
}
template <bool SceneConfig::*M>
Value getB(const SceneConfig& c, std::size_t) {
  Value v;
  v.boolean = c.*M;
  return v;
}

template <std::string SceneConfig::*M>
void setS(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.text;
}
template <std::string SceneConfig::*M>
Value getS(const SceneConfig& c, std::size_t) {
  Value v;
  v.text = c.*M;
  return v;
}

template <Vec3d SceneConfig::*M>
void setV(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.vec;
}
template <Vec3d SceneConfig::*M>
Value getV(const SceneConfig& c, std::size_t) {
  Value v;
  v.vec = c.*M;
  return v;
}

// A BoxRegion corner of a top-level member (domain, container).
template <BoxRegion SceneConfig::*B, Vec3d BoxRegion::*M>
void setBox(SceneConfig& c, std::size_t, const Value& v) {
  (c.*B).*M = v.vec;
}
template <BoxRegion SceneConfig::*B, Vec3d BoxRegion::*M>
Value getBox(const SceneConfig& c, std::size_t) {
  Value v;
  v.vec = (c.*B).*M;
  return v;
}

Value vecValue(const Vec3d& a) {
  Value v;
  v.vec = a;
  return v;
}

// output.fields: duplicates dropped, "position" always present (first when it was omitted).
void setFields(SceneConfig& c, std::size_t, const Value& v) {
  std::vector<std::string> out;
  for (const auto& f : v.list) {
    bool seen = false;
    for (const auto& o : out) seen = seen || o == f;
    if (!seen) out.push_back(f);
  }
  bool has_position = false;
  for (const auto& o : out) has_position = has_position || o == "position";
  if (!has_position) out.insert(out.begin(), "position");
  c.fields = out;
}
Value getFields(const SceneConfig& c, std::size_t) {
  Value v;
  v.list = c.fields;
  return v;
}

const std::vector<std::string> kNone;

}  // namespace

// ---- the table ---------------------------------------------------------------------------------

const std::vector<Section>& sections() {
  static const std::vector<Section> s{
      {"scene", SectionKind::Table, 0, "scene identification"},
      {"domain", SectionKind::Table, 0, "simulation domain (particles leaving it are removed)"},
      {"particles", SectionKind::Table, 0, "particle sampling"},
      {"container", SectionKind::OptionalTable, 0, "optional box of boundary particles"},
      {"physics", SectionKind::Table, 0, "physical constants"},
      {"sph", SectionKind::Table, 0, "SPH discretisation"},
      {"solver", SectionKind::Table, 0, "pressure solver (WCSPH or PCISPH)"},
      {"eos", SectionKind::Table, 0, "equation of state (Tait)"},
      {"time", SectionKind::Table, 0, "time stepping"},
      {"output", SectionKind::Table, 0, "HDF5/XDMF output"},
      {"surface", SectionKind::Table, 0, "free-surface detection"},
      {"guards", SectionKind::Table, 0, "run-time sanity guards"},
      {"distribution", SectionKind::Table, 0, "MPI domain decomposition"},
      {"checkpoint", SectionKind::Table, 0, "restart checkpoints (sph run --restart)"},
      {"fluid", SectionKind::ArrayOfTables, 1, "boxes filled with fluid particles (one or more)"},
      {"obstacle", SectionKind::ArrayOfTables, 0, "solid boxes of boundary particles"},
  };
  return s;
}

const std::vector<Key>& keys() {
  using T = Type;
  using C = SceneConfig;
  const Range none{};
  static const std::vector<Key> k{
      // scene
      {"scene", "name", T::String, "", false, "file stem", none, kNone,
       "scene name used in output file names and metadata", setS<&C::name>, getS<&C::name>},
      {"scene", "description", T::String, "", false, nullptr, none, kNone, "free-text description",
       setS<&C::description>, getS<&C::description>},
      // domain
      {"domain", "min", T::Vec3, "m", true, nullptr, none, kNone, "lower corner of the domain",
       setBox<&C::domain, &BoxRegion::min>, getBox<&C::domain, &BoxRegion::min>},
      {"domain", "max", T::Vec3, "m", true, nullptr, none, kNone, "upper corner of the domain",
       setBox<&C::domain, &BoxRegion::max>, getBox<&C::domain, &BoxRegion::max>},
      // particles
      {"particles", "spacing", T::Number, "m", true, nullptr, openClosed(0, 1), kNone,
       "initial particle spacing dx", setD<&C::spacing>, getD<&C::spacing>},
      // container
      {"container", "min", T::Vec3, "m", true, nullptr, none, kNone,
       "lower corner of the container's inner wall faces", setBox<&C::container, &BoxRegion::min>,
       getBox<&C::container, &BoxRegion::min>},
      {"container", "max", T::Vec3, "m", true, nullptr, none, kNone,
       "upper corner of the container's inner wall faces", setBox<&C::container, &BoxRegion::max>,
       getBox<&C::container, &BoxRegion::max>},
      {"container", "open_top", T::Bool, "", false, nullptr, none, kNone, "leave out the top wall",
       setB<&C::container_open_top>, getB<&C::container_open_top>},
      {"container", "layers", T::Integer, "1", false, nullptr, closed(0, 8), kNone,
       "boundary particle layers per wall and obstacle face; 0 = enough to cover the support "
       "radius (walls then continue the fluid lattice; thinner walls use Akinci volumes)", setI<&C::container_layers>,
       getI<&C::container_layers>},
      // physics
      {"physics", "gravity", T::Vec3, "m/s^2", false, nullptr, none, kNone,
       "gravitational acceleration", setV<&C::gravity>, getV<&C::gravity>},
      {"physics", "rest_density", T::Number, "kg/m^3", false, nullptr, closed(1, 1e5), kNone,
       "rest density rho0", setD<&C::rest_density>, getD<&C::rest_density>},
      {"physics", "viscosity_alpha", T::Number, "1", false, nullptr, closed(0, 1), kNone,
       "artificial viscosity coefficient (0 disables)", setD<&C::viscosity_alpha>,
       getD<&C::viscosity_alpha>},
      // sph
      {"sph",
       "kernel",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"cubic_spline", "wendland_c2"},
       "smoothing kernel",
       setS<&C::kernel>,
       getS<&C::kernel>},
      {"sph", "h_factor", T::Number, "1", false, nullptr, closed(0.5, 3), kNone,
       "smoothing length h = h_factor * spacing", setD<&C::h_factor>, getD<&C::h_factor>},
      {"sph", "max_block_particles", T::Integer, "1", false, nullptr, closed(8, 1024), kNone,
       "maximum particles per neighbour block", setI<&C::max_block_particles>,
       getI<&C::max_block_particles>},
      // solver
      {"solver",
       "method",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"wcsph", "pcisph"},
       "pressure solver: wcsph (weakly compressible, Tait; dt from the speed of sound) or pcisph "
       "(Solenthaler & Pajarola 2009: predictive-corrective pressure iterations; dt from the flow "
       "speed, time.cfl * h / max |v|, and the force criterion, not from the speed of sound)",
       setS<&C::solver>,
       getS<&C::solver>},
      {"solver", "density_error", T::Number, "1", false, nullptr, openClosed(0, 0.1), kNone,
       "PCISPH: target of the largest relative compression (rho* - rho0) / rho0 of a fluid "
       "particle; iterations stop below it",
       setD<&C::density_error>, getD<&C::density_error>},
      {"solver", "max_iterations", T::Integer, "1", false, nullptr, closed(1, 1000), kNone,
       "PCISPH: iteration cap per step (a step that reaches it without meeting "
       "solver.density_error logs a warning)",
       setI<&C::max_iterations>, getI<&C::max_iterations>},
      {"solver", "min_iterations", T::Integer, "1", false, nullptr, closed(1, 1000), kNone,
       "PCISPH: iterations per step at least", setI<&C::min_iterations>,
       getI<&C::min_iterations>},
      {"solver", "warm_start", T::Bool, "", false, nullptr, none, kNone,
       "PCISPH: start each step's pressure from the previous step's instead of 0 (the paper)",
       setB<&C::warm_start>, getB<&C::warm_start>},
      // eos
      {"eos", "max_speed", T::Number, "m/s", false, nullptr, closed(0, 1e3), kNone,
       "expected maximum flow speed (0 = sqrt(2 g H) of the fluid)", setD<&C::max_speed>,
       getD<&C::max_speed>},
      {"eos", "sound_speed_factor", T::Number, "1", false, nullptr, closed(1, 100), kNone,
       "sound speed c0 = factor * max_speed", setD<&C::sound_speed_factor>,
       getD<&C::sound_speed_factor>},
      {"eos", "gamma", T::Integer, "1", false, nullptr, closed(1, 7), kNone, "Tait exponent",
       setI<&C::gamma>, getI<&C::gamma>},
      {"eos", "clamp_negative", T::Bool, "", false, nullptr, none, kNone,
       "clamp negative pressure to zero", setB<&C::clamp_negative_pressure>,
       getB<&C::clamp_negative_pressure>},
      // time
      {"time", "end", T::Number, "s", false, nullptr, openClosed(0, 1e6), kNone,
       "simulated end time", setD<&C::end_time>, getD<&C::end_time>},
      {"time", "cfl", T::Number, "1", false, nullptr, openClosed(0, 2), kNone,
       "CFL number: dt <= cfl h / (c0 + max |v|) for wcsph, dt <= cfl h / max |v| for pcisph",
       setD<&C::cfl>, getD<&C::cfl>},
      {"time", "dt_max", T::Number, "s", false, nullptr, openClosed(0, 1), kNone,
       "largest time step", setD<&C::dt_max>, getD<&C::dt_max>},
      {"time", "max_steps", T::Integer, "1", false, nullptr, atLeast(0), kNone,
       "step limit (0 = unlimited)", setL<&C::max_steps>, getL<&C::max_steps>},
      // output
      {"output", "interval", T::Number, "s", false, nullptr, closed(0, 1e6), kNone,
       "simulated time between outputs (0 disables output)", setD<&C::output_interval>,
       getD<&C::output_interval>},
      {"output",
       "fields",
       T::StringList,
       "",
       false,
       "all",
       none,
       {"position", "velocity", "density", "pressure", "id"},
       "particle fields written (position always)",
       setFields,
       getFields},
      // surface
      {"surface", "com_threshold", T::Number, "1", false, nullptr, closed(0, 2), kNone,
       "centre-of-mass offset threshold, in units of h", setD<&C::surface_com_threshold>,
       getD<&C::surface_com_threshold>},
      {"surface", "min_neighbours", T::Integer, "1", false, nullptr, closed(0, 1000), kNone,
       "particles with fewer neighbours are surface", setI<&C::surface_min_neighbours>,
       getI<&C::surface_min_neighbours>},
      // guards
      {"guards", "density_max_ratio", T::Number, "1", false, nullptr, openClosed(1, 100), kNone,
       "abort when rho > ratio * rho0", setD<&C::density_max_ratio>, getD<&C::density_max_ratio>},
      {"guards", "density_min_ratio", T::Number, "1", false, nullptr, closedOpen(0, 1), kNone,
       "abort when rho < ratio * rho0", setD<&C::density_min_ratio>, getD<&C::density_min_ratio>},
      // distribution
      {"distribution", "rebalance_threshold", T::Number, "1", false, nullptr, openClosed(0, 10),
       kNone, "re-split the Z-order key range over the MPI ranks when max/mean load - 1 exceeds this",
       setD<&C::rebalance_threshold>, getD<&C::rebalance_threshold>},
      // checkpoint
      {"checkpoint", "interval_steps", T::Integer, "1", false, nullptr, closed(0, 1e9), kNone,
       "write a restart checkpoint every this many steps (0 = off)",
       setL<&C::checkpoint_interval_steps>, getL<&C::checkpoint_interval_steps>},
      {"checkpoint", "keep", T::Integer, "1", false, nullptr, closed(1, 100), kNone,
       "number of most recent checkpoints kept", setI<&C::checkpoint_keep>,
       getI<&C::checkpoint_keep>},
      {"checkpoint", "wall_limit", T::Number, "s", false, nullptr, closed(0, 1e7), kNone,
       "checkpoint and stop after this much wall-clock time (0 = none)",
       setD<&C::checkpoint_wall_limit>, getD<&C::checkpoint_wall_limit>},
      // [[fluid]]
      {"fluid", "min", T::Vec3, "m", true, nullptr, none, kNone, "lower corner of the fluid box",
       [](C& c, std::size_t i, const Value& v) { c.fluids.at(i).box.min = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.fluids.at(i).box.min); }},
      {"fluid", "max", T::Vec3, "m", true, nullptr, none, kNone, "upper corner of the fluid box",
       [](C& c, std::size_t i, const Value& v) { c.fluids.at(i).box.max = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.fluids.at(i).box.max); }},
      {"fluid", "velocity", T::Vec3, "m/s", false, nullptr, none, kNone, "initial velocity",
       [](C& c, std::size_t i, const Value& v) { c.fluids.at(i).velocity = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.fluids.at(i).velocity); }},
      // [[obstacle]]
      {"obstacle", "min", T::Vec3, "m", true, nullptr, none, kNone,
       "lower corner of the obstacle box",
       [](C& c, std::size_t i, const Value& v) { c.obstacles.at(i).box.min = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.obstacles.at(i).box.min); }},
      {"obstacle", "max", T::Vec3, "m", true, nullptr, none, kNone,
       "upper corner of the obstacle box",
       [](C& c, std::size_t i, const Value& v) { c.obstacles.at(i).box.max = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.obstacles.at(i).box.max); }},
  };
  return k;
}

std::string Key::path() const { return std::string(section) + "." + name; }

const Section* findSection(std::string_view name) {
  for (const auto& s : sections())
    if (name == s.name) return &s;
  return nullptr;
}

const Key* findKey(std::string_view section, std::string_view name) {
  for (const auto& k : keys())
    if (section == k.section && name == k.name) return &k;
  return nullptr;
}

std::vector<const Key*> keysOf(std::string_view section) {
  std::vector<const Key*> out;
  for (const auto& k : keys())
    if (section == k.section) out.push_back(&k);
  return out;
}

SceneConfig defaultsForHelp() {
  SceneConfig c;
  c.fluids.resize(1);
  c.obstacles.resize(1);
  return c;
}

// ---- formatting --------------------------------------------------------------------------------

std::string typeName(Type t) {
  switch (t) {
    case Type::Number:
      return "number";
    case Type::Integer:
      return "integer";
    case Type::Bool:
      return "bool";
    case Type::String:
      return "string";
    case Type::Enum:
      return "enum";
    case Type::Vec3:
      return "vec3";
    case Type::StringList:
      return "string list";
  }
  return "?";
}

std::string typeDescription(const Key& k) {
  std::string s;
  switch (k.type) {
    case Type::Number:
      s = "number";
      break;
    case Type::Integer:
      s = "integer";
      break;
    case Type::Bool:
      s = "boolean";
      break;
    case Type::String:
      s = "string";
      break;
    case Type::Enum:
      s = "string";
      break;
    case Type::Vec3:
      s = "vec3 [x, y, z] of numbers";
      break;
    case Type::StringList:
      s = "list of strings";
      break;
  }
  if (k.unit[0] != '\0') s += fmt::format(" ({})", k.unit);
  return s;
}

std::string formatDouble(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::string s = fmt::format("{}", v);  // shortest representation that reads back exactly
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

std::string quoteString(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (u < 0x20 || u == 0x7f)
          out += fmt::format("\\u{:04X}", static_cast<unsigned>(u));
        else
          out += ch;
    }
  }
  return out + "\"";
}

std::string formatValue(const Key& k, const Value& v) {
  switch (k.type) {
    case Type::Number:
      return formatDouble(v.number);
    case Type::Integer:
      return std::to_string(v.integer);
    case Type::Bool:
      return v.boolean ? "true" : "false";
    case Type::String:
    case Type::Enum:
      return quoteString(v.text);
    case Type::Vec3:
      return fmt::format("[{}, {}, {}]", formatDouble(v.vec[0]), formatDouble(v.vec[1]),
                         formatDouble(v.vec[2]));
    case Type::StringList: {
      std::string s = "[";
      for (std::size_t i = 0; i < v.list.size(); ++i) s += (i ? ", " : "") + quoteString(v.list[i]);
      return s + "]";
    }
  }
  return "";
}

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < items.size(); ++i) s += (i ? sep : "") + items[i];
  return s;
}

std::string rangeText(const Key& k) {
  if (k.type == Type::Enum) return join(k.allowed, " | ");
  if (k.type == Type::StringList) return "subset of {" + join(k.allowed, ", ") + "}";
  return k.range.text();
}

std::string defaultText(const Key& k) {
  if (k.required) return "required";
  if (k.default_note) return k.default_note;
  return formatValue(k, k.get(defaultsForHelp(), 0));
}

}  // namespace sph::schema
