// Scene files: TOML (toml++) checked against the schema (schema.cpp) and stored into SceneConfig.
// Order of work: parse -> apply --set overrides -> structure (unknown sections/keys) -> values
// (types, ranges, enums) -> required keys -> cross checks (config_checks.cpp; the error context
// both share is config_context.h).
#define TOML_HEADER_ONLY 1
#include "core/config.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>

#include "collision.cuh"
#include "core/config_context.h"
#include "core/schema.h"

namespace sph {
namespace {

using schema::Key;
using schema::Section;
using schema::SectionKind;
using schema::Type;
using schema::Value;
using config_detail::Context;
using config_detail::crossChecks;
using config_detail::vecText;

// ---- helpers -----------------------------------------------------------------------------------

// Optimal string alignment distance (Levenshtein plus adjacent transpositions).
std::size_t editDistance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1, 0));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  }
  return d[n][m];
}

// The nearest candidate within max(2, len/3) edits, or "" when none is close enough.
std::string nearest(const std::string& word, const std::vector<std::string>& candidates) {
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  std::string best;
  std::size_t best_d = limit + 1;
  for (const auto& c : candidates) {
    const std::size_t d = editDistance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

bool safeNameChar(char ch) {
  return std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-';
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}


std::vector<std::string> sectionNames() {
  std::vector<std::string> out;
  for (const auto& s : schema::sections()) out.emplace_back(s.name);
  return out;
}

std::vector<std::string> keyNames(std::string_view section) {
  std::vector<std::string> out;
  for (const Key* k : schema::keysOf(section)) out.emplace_back(k->name);
  return out;
}

// The value of a node as compact TOML-like text.
std::string nodeText(const toml::node& n) {
  if (auto s = n.as_string()) return schema::quoteString(s->get());
  if (auto i = n.as_integer()) return std::to_string(i->get());
  if (auto f = n.as_floating_point()) return fmt::format("{}", f->get());
  if (auto b = n.as_boolean()) return b->get() ? "true" : "false";
  if (auto a = n.as_array()) {
    std::string s = "[";
    for (std::size_t i = 0; i < a->size(); ++i) s += (i ? ", " : "") + nodeText(*a->get(i));
    return s + "]";
  }
  if (n.is_table()) return "{...}";
  std::ostringstream os;
  if (auto d = n.as_date()) os << *d;
  if (auto t = n.as_time()) os << *t;
  if (auto dt = n.as_date_time()) os << *dt;
  return os.str();
}

// "<toml type> <value>" for messages, e.g. `string "soon"`, `array of 2 [0, 1]`.
std::string describeNode(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string:
      return "string " + nodeText(n);
    case toml::node_type::integer:
      return "integer " + nodeText(n);
    case toml::node_type::floating_point:
      return "floating-point " + nodeText(n);
    case toml::node_type::boolean:
      return "boolean " + nodeText(n);
    case toml::node_type::array:
      return fmt::format("array of {} {}", n.as_array()->size(), nodeText(n));
    case toml::node_type::table:
      return "table";
    case toml::node_type::date:
      return "date " + nodeText(n);
    case toml::node_type::time:
      return "time " + nodeText(n);
    case toml::node_type::date_time:
      return "date-time " + nodeText(n);
    default:
      return "nothing";
  }
}

std::optional<double> numberOf(const toml::node& n) {
  if (auto i = n.as_integer()) return static_cast<double>(i->get());
  if (auto f = n.as_floating_point()) return f->get();
  return std::nullopt;
}

std::string withUnit(double v, const std::string& unit) {
  return unit == "1" || unit.empty() ? fmt::format("{}", v) : fmt::format("{} {}", v, unit);
}

// ---- --set overrides ---------------------------------------------------------------------------

void applyOverride(Context& cx, toml::table& root, const std::string& text) {
  const std::string arg = "--set " + text;
  const auto eq = text.find('=');
  if (eq == std::string::npos)
    cx.failRaw(fmt::format("{}: malformed override, expected section.key=value", arg));
  const std::string lhs = trim(text.substr(0, eq));
  const std::string rhs = trim(text.substr(eq + 1));
  const auto dot = lhs.find('.');
  if (dot == std::string::npos)
    cx.failRaw(fmt::format("{}: expected section.key=value, '{}' names no section", arg, lhs));
  std::string sec = lhs.substr(0, dot);
  const std::string name = lhs.substr(dot + 1);
  std::optional<std::size_t> index;
  if (const auto br = sec.find('['); br != std::string::npos) {
    const std::string digits = sec.substr(br + 1, sec.size() - br - 2);
    if (sec.back() != ']' || digits.empty() ||
        digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9)
      cx.failRaw(fmt::format("{}: malformed element index in '{}'", arg, lhs));
    index = std::stoul(digits);
    sec = sec.substr(0, br);
  }
  const Section* s = schema::findSection(sec);
  if (!s) {
    const std::string best = nearest(sec, sectionNames());
    cx.failRaw(best.empty()
                   ? fmt::format("{}: unknown section '{}'; valid sections: {}", arg, sec,
                                 schema::join(sectionNames(), ", "))
                   : fmt::format("{}: unknown section '{}'; did you mean '{}'?", arg, sec, best));
  }
  const std::string prefix = index ? fmt::format("{}[{}]", sec, *index) : sec;
  const Key* k = schema::findKey(sec, name);
  if (!k) {
    const std::string best = nearest(name, keyNames(sec));
    cx.failRaw(best.empty() ? fmt::format("{}: unknown key '{}.{}'; valid keys of {}: {}", arg,
                                          prefix, name, sec, schema::join(keyNames(sec), ", "))
                            : fmt::format("{}: unknown key '{}.{}'; did you mean '{}.{}'?", arg,
                                          prefix, name, prefix, best));
  }
  const bool is_array = s->kind == SectionKind::ArrayOfTables;
  if (is_array && !index)
    cx.failRaw(fmt::format("{}: [[{}]] is an array of tables; address an element as {}[0].{}", arg,
                           sec, sec, name));
  if (!is_array && index) cx.failRaw(fmt::format("{}: [{}] is not an array of tables", arg, sec));

  // The value in TOML syntax, else a bare string.
  toml::table parsed;
  bool ok = false;
  try {
    const std::string doc = "v = " + rhs;
    parsed = toml::parse(std::string_view(doc), std::string_view("--set"));
    ok = parsed.size() == 1 && parsed.contains("v");
  } catch (const toml::parse_error&) {
    ok = false;
  }

  toml::table* target = nullptr;
  if (!is_array) {
    if (!root.contains(sec)) root.insert(sec, toml::table{});
    target = root.get(sec)->as_table();
    if (!target) cx.failRaw(fmt::format("{}: '{}' in the scene is not a table", arg, sec));
  } else {
    if (!root.contains(sec)) root.insert(sec, toml::array{});
    toml::array* arr = root.get(sec)->as_array();
    if (!arr) cx.failRaw(fmt::format("{}: '{}' in the scene is not an array of tables", arg, sec));
    if (*index == arr->size()) arr->push_back(toml::table{});
    if (*index > arr->size())
      cx.failRaw(fmt::format("{}: index {} out of range, the scene has {} [[{}]] table(s)", arg,
                             *index, arr->size(), sec));
    target = arr->get(*index)->as_table();
    if (!target) cx.failRaw(fmt::format("{}: {} in the scene is not a table", arg, prefix));
  }
  if (ok)
    target->insert_or_assign(name, std::move(*parsed.get("v")));
  else
    target->insert_or_assign(name, rhs);
  cx.override_text[prefix + "." + name] = text;
}

// ---- structure: unknown sections and keys ------------------------------------------------------

void checkKeys(const Context& cx, const toml::table& t, const Section& s,
               const std::string& prefix) {
  for (auto&& [key, node] : t) {
    const std::string name(key.str());
    if (schema::findKey(s.name, name)) continue;
    const std::string best = nearest(name, keyNames(s.name));
    const std::string full = prefix + "." + name;
    std::string msg =
        best.empty() ? fmt::format("unknown key '{}'; valid keys of {}: {}", full, prefix,
                                   schema::join(keyNames(s.name), ", "))
                     : fmt::format("unknown key '{}'; did you mean '{}.{}'?", full, prefix, best);
    cx.failRaw(msg + cx.where(full, &key.source()));
  }
}

void checkStructure(const Context& cx, const toml::table& root) {
  for (auto&& [key, node] : root) {
    const std::string name(key.str());
    const Section* s = schema::findSection(name);
    if (!s) {
      std::string msg;
      std::vector<std::string> same;  // a section key written at the top level
      for (const auto& k : schema::keys())
        if (name == k.name) same.push_back(k.path());
      const std::string best = nearest(name, sectionNames());
      if (!node.is_table() && !node.is_array() && !same.empty())
        msg = fmt::format("unknown key '{}' (keys belong to a section); did you mean '{}'?", name,
                          schema::join(same, "' or '"));
      else if (!best.empty())
        msg = fmt::format("unknown section '{}'; did you mean '{}'?", name, best);
      else
        msg = fmt::format("unknown section '{}'; valid sections: {}", name,
                          schema::join(sectionNames(), ", "));
      cx.failRaw(msg + cx.where(name, &key.source()));
    }
    if (s->kind != SectionKind::ArrayOfTables) {
      if (!node.is_table())
        cx.fail(name, fmt::format("expected a table [{}], got {}", name, describeNode(node)),
                &node);
      checkKeys(cx, *node.as_table(), *s, name);
      continue;
    }
    const toml::array* arr = node.as_array();
    if (!arr)
      cx.fail(name,
              fmt::format("expected an array of tables [[{}]], got {}", name, describeNode(node)),
              &node);
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const std::string prefix = fmt::format("{}[{}]", name, i);
      const toml::node& el = *arr->get(i);
      if (!el.is_table())
        cx.fail(prefix, fmt::format("expected a table, got {}", describeNode(el)), &el);
      checkKeys(cx, *el.as_table(), *s, prefix);
    }
  }
}

// ---- values ------------------------------------------------------------------------------------

void checkRange(const Context& cx, const std::string& full, const Key& k, double v,
                const toml::node& n) {
  if (k.range.contains(v)) return;
  const std::string unit = k.unit;
  cx.fail(full,
          fmt::format("value {} is out of range {}{}", withUnit(v, unit), k.range.text(),
                      unit == "1" ? " (dimensionless)" : " " + unit),
          &n);
}

Value convert(const Context& cx, const std::string& full, const Key& k, const toml::node& n) {
  auto typeError = [&]() {
    cx.fail(full, fmt::format("expected {}, got {}", schema::typeDescription(k), describeNode(n)),
            &n);
  };
  auto finite = [&](double d) {
    if (!std::isfinite(d))
      cx.fail(full, fmt::format("expected a finite number, got {}", describeNode(n)), &n);
  };
  auto allowed = [&](const std::string& s, const std::string& what) {
    if (std::find(k.allowed.begin(), k.allowed.end(), s) != k.allowed.end()) return;
    const std::string best = nearest(s, k.allowed);
    cx.fail(full,
            fmt::format("unknown {} {}{}; allowed values: {}", what, schema::quoteString(s),
                        best.empty() ? "" : fmt::format(" (did you mean '{}'?)", best),
                        schema::join(k.allowed, ", ")),
            &n);
  };
  Value v;
  switch (k.type) {
    case Type::Number: {
      const auto d = numberOf(n);
      if (!d) typeError();
      finite(*d);
      checkRange(cx, full, k, *d, n);
      v.number = *d;
      break;
    }
    case Type::Integer: {
      const auto i = n.as_integer();
      if (!i) typeError();
      v.integer = i->get();
      checkRange(cx, full, k, static_cast<double>(v.integer), n);
      break;
    }
    case Type::Bool: {
      const auto b = n.as_boolean();
      if (!b) typeError();
      v.boolean = b->get();
      break;
    }
    case Type::String:
    case Type::Enum: {
      const auto s = n.as_string();
      if (!s) typeError();
      v.text = s->get();
      if (k.type == Type::Enum) allowed(v.text, "value");
      break;
    }
    case Type::Vec3: {
      const auto a = n.as_array();
      if (!a || a->size() != 3) typeError();
      for (std::size_t i = 0; i < 3; ++i) {
        const auto d = numberOf(*a->get(i));
        if (!d) typeError();
        finite(*d);
        v.vec[i] = *d;
      }
      break;
    }
    case Type::StringList: {
      const auto a = n.as_array();
      if (!a) typeError();
      for (std::size_t i = 0; i < a->size(); ++i) {
        const auto s = a->get(i)->as_string();
        if (!s) typeError();
        if (!k.allowed.empty()) allowed(s->get(), "entry");
        v.list.push_back(s->get());
      }
      break;
    }
  }
  return v;
}

void readTable(const Context& cx, SceneConfig& cfg, const toml::table& t, const Section& s,
               const std::string& prefix, std::size_t index) {
  for (const Key* k : schema::keysOf(s.name)) {
    if (const toml::node* n = t.get(k->name))
      k->set(cfg, index, convert(cx, prefix + "." + k->name, *k, *n));
  }
}

void requireKeys(const Context& cx, const toml::table& t, const Section& s,
                 const std::string& prefix) {
  for (const Key* k : schema::keysOf(s.name)) {
    if (k->required && !t.contains(k->name))
      cx.fail(prefix + "." + k->name, fmt::format("missing required key: {}, {}", k->description,
                                                  schema::typeDescription(*k)));
  }
}

// [[fluid]], [[obstacle]], [[probe]] + [[gauge]] counts against the limits, before any table is
// read (a file of a million boxes fails here, not after minutes of checks).
void checkCount(const Context& cx, const toml::table& root, std::string_view section,
                std::size_t count) {
  if (section == "fluid" && count > kMaxFluidBoxes)
    cx.fail("fluid", fmt::format("{} [[fluid]] boxes, more than the limit of {}; merge adjacent "
                                 "boxes", count, kMaxFluidBoxes));
  // The collision pass has a fixed table of boxes (the container takes one).
  const std::size_t max_obstacles = std::size_t(kMaxCollisionBoxes) - 1;
  if (section == "obstacle" && count > max_obstacles)
    cx.fail("obstacle", fmt::format("{} [[obstacle]] boxes, more than the limit of {}", count,
                                    max_obstacles));
  if (section == "emitter" && count > kMaxEmitters)
    cx.fail("emitter", fmt::format("{} [[emitter]] tables, more than the limit of {}", count,
                                   kMaxEmitters));
  if (section == "probe" || section == "gauge") {
    auto size = [&](const char* name) {
      const toml::array* a = root.get(name) ? root.get(name)->as_array() : nullptr;
      return a ? a->size() : std::size_t(0);
    };
    const std::size_t probes = size("probe") + size("gauge");
    if (probes > kMaxProbes)
      cx.fail(std::string(section), fmt::format("{} [[probe]] and [[gauge]] tables, more than the "
                                                "limit of {}", probes, kMaxProbes));
  }
}

// The file stem, made a valid scene.name: other characters become '_', at most 64 of them, and a
// leading '.' or '-' gets a "scene_" prefix.
std::string defaultName(const std::string& path) {
  std::string stem = std::filesystem::path(path).stem().string();
  for (char& ch : stem)
    if (!safeNameChar(ch)) ch = '_';
  if (stem.empty()) return "scene";
  if (stem[0] == '.' || stem[0] == '-') stem = "scene_" + stem;
  return stem.substr(0, kMaxSceneNameLength);
}

}  // namespace

// ---- public API --------------------------------------------------------------------------------

int latticeNeighbours(double h_factor) {
  const double r = 2.0 * h_factor;  // support radius in spacings
  const int n = int(std::ceil(r));
  int count = 0;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k)
        if ((i || j || k) && double(i * i + j * j + k * k) < r * r) ++count;
  return count;
}

std::string sceneNameProblem(const std::string& name) {
  if (name.empty()) return "is empty; it names the output folder out/<name>";
  if (name.size() > kMaxSceneNameLength)
    return fmt::format("is {} characters long, more than {}", name.size(), kMaxSceneNameLength);
  for (char ch : name)
    if (!safeNameChar(ch))
      return fmt::format("contains {}: a name is one path component of letters, digits, '.', "
                         "'_' and '-' (it names the output folder out/<name>)",
                         ch == '/' ? "'/'" : fmt::format("the character 0x{:02x}", (unsigned char)ch));
  if (name[0] == '.' || name[0] == '-')
    return "starts with '.' or '-' (a hidden folder, '..', or an option-like name)";
  return "";
}

SceneConfig parseScene(const std::string& toml_text, const std::string& path,
                       const std::vector<std::string>& overrides) {
  Context cx;
  cx.path = path;
  if (toml_text.size() > kMaxSceneFileBytes)
    cx.failRaw(fmt::format("the scene is {} bytes, more than the limit of {} MiB", toml_text.size(),
                           kMaxSceneFileBytes >> 20));
  toml::table root;
  try {
    root = toml::parse(std::string_view(toml_text), std::string_view(path));
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}: TOML syntax error at line {}, column {}: {}", path,
                                  e.source().begin.line, e.source().begin.column, e.description()));
  }
  for (const auto& o : overrides) applyOverride(cx, root, o);
  checkStructure(cx, root);

  SceneConfig cfg;
  const toml::table empty;
  for (const auto& s : schema::sections()) {
    const toml::node* n = root.get(s.name);
    if (s.kind == SectionKind::ArrayOfTables) {
      const toml::array* arr = n ? n->as_array() : nullptr;
      const std::size_t count = arr ? arr->size() : 0;
      if (count < s.min_count)
        cx.fail(s.name, fmt::format("at least {} [[{}]] table(s) required, {} given", s.min_count,
                                    s.name, count));
      checkCount(cx, root, s.name, count);
      if (std::string_view(s.name) == "fluid") cfg.fluids.resize(count);
      if (std::string_view(s.name) == "obstacle") cfg.obstacles.resize(count);
      if (std::string_view(s.name) == "emitter") cfg.emitters.resize(count);
      if (std::string_view(s.name) == "probe") cfg.probes.resize(count);
      if (std::string_view(s.name) == "gauge") cfg.gauges.resize(count);
      for (std::size_t i = 0; i < count; ++i)
        readTable(cx, cfg, *arr->get(i)->as_table(), s, fmt::format("{}[{}]", s.name, i), i);
      continue;
    }
    if (!n && s.kind == SectionKind::OptionalTable) continue;
    if (std::string_view(s.name) == "container") cfg.has_container = true;
    if (std::string_view(s.name) == "catalyst") cfg.has_catalyst = true;
    readTable(cx, cfg, n ? *n->as_table() : empty, s, s.name, 0);
  }
  for (const auto& s : schema::sections()) {
    const toml::node* n = root.get(s.name);
    if (s.kind == SectionKind::ArrayOfTables) {
      if (!n) continue;
      const toml::array& arr = *n->as_array();
      for (std::size_t i = 0; i < arr.size(); ++i)
        requireKeys(cx, *arr.get(i)->as_table(), s, fmt::format("{}[{}]", s.name, i));
    } else if (n || s.kind == SectionKind::Table) {
      requireKeys(cx, n ? *n->as_table() : empty, s, s.name);
    }
  }
  if (!root["scene"]["name"]) cfg.name = defaultName(path);
  crossChecks(cx, cfg);
  return cfg;
}

SceneConfig loadScene(const std::string& path, const std::vector<std::string>& overrides) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f)
    throw ConfigError(fmt::format("cannot open scene file '{}': {}", path, std::strerror(errno)));
  std::string text;
  char buf[65536];
  std::size_t got = 0;
  // Read at most one byte past the limit (a pipe or device has no size to check first).
  while (text.size() <= kMaxSceneFileBytes && (got = std::fread(buf, 1, sizeof buf, f)) > 0)
    text.append(buf, got);
  const bool bad = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (bad)
    throw ConfigError(fmt::format("cannot open scene file '{}': {}", path, std::strerror(err)));
  if (text.size() > kMaxSceneFileBytes)
    throw ConfigError(fmt::format("{}: the scene file is larger than the limit of {} MiB; scenes "
                                  "are boxes and probes, not particle data",
                                  path, kMaxSceneFileBytes >> 20));
  return parseScene(text, path, overrides);
}

namespace {

// The keys added after checkpoint format 4 that the restart hash leaves out while they hold
// their defaults (config.h). gauge.method is not among them: its default changed the gauges'
// reading, and a restart must not switch a probes.csv from one method to the other.
bool addedKeyAtDefault(const Key& k, const SceneConfig& s, std::size_t i) {
  static const SceneConfig d;
  const std::string p = k.path();
  if (p == "domain.outflow") return s.outflow == d.outflow;
  if (p == "sph.density") return s.density == d.density;
  if (p == "sph.density_diffusion") return s.density_diffusion == d.density_diffusion;
  if (p == "sph.density_diffusion_coefficient")
    return s.density_diffusion_coefficient == d.density_diffusion_coefficient;
  if (p == "sph.wall_density") return s.wall_density == d.wall_density;
  if (p == "sph.shifting") return s.shifting == d.shifting;
  if (p == "sph.shifting_coefficient") return s.shifting_coefficient == d.shifting_coefficient;
  if (p == "sph.shifting_surface_divergence")
    return s.shifting_surface_divergence == d.shifting_surface_divergence;
  if (p == "distribution.interior_during_exchange")
    return s.interior_during_exchange == d.interior_during_exchange;
  if (p == "render.compositing") return s.render_compositing == d.render_compositing;
  if (p == "render.depth_compositing")
    return s.render_depth_compositing == d.render_depth_compositing;
  if (p == "probe.diameter") return s.probes.at(i).diameter == PointProbe{}.diameter;
  return false;
}

}  // namespace

std::string resolvedSceneToml(const SceneConfig& scene, bool legacy_hash) {
  std::string out =
      "# Resolved sph scene: every key with defaults filled in.\n"
      "# Comments give each key's type, unit, description and range.\n";
  auto emitTable = [&](const Section& s, std::size_t index, bool array) {
    out += array ? fmt::format("\n[[{}]]\n", s.name) : fmt::format("\n[{}]\n", s.name);
    for (const Key* k : schema::keysOf(s.name)) {
      if (legacy_hash && addedKeyAtDefault(*k, scene, index)) continue;
      const std::string range = schema::rangeText(*k);
      const bool listed = k->type == Type::Enum || k->type == Type::StringList;
      out += fmt::format("# {}: {}; {}{}\n", k->name, schema::typeDescription(*k), k->description,
                         range.empty() ? "" : (listed ? "; allowed: " : "; range ") + range);
      out += fmt::format("{} = {}\n", k->name, schema::formatValue(*k, k->get(scene, index)));
    }
  };
  for (const auto& s : schema::sections()) {
    const std::string_view name = s.name;
    if (s.kind == SectionKind::ArrayOfTables) {
      const std::size_t count = name == "fluid"      ? scene.fluids.size()
                                : name == "obstacle" ? scene.obstacles.size()
                                : name == "emitter"  ? scene.emitters.size()
                                : name == "probe"    ? scene.probes.size()
                                                     : scene.gauges.size();
      for (std::size_t i = 0; i < count; ++i) emitTable(s, i, true);
    } else if (s.kind == SectionKind::Table || (name == "container" && scene.has_container) ||
               (name == "catalyst" && scene.has_catalyst)) {
      emitTable(s, 0, false);
    }
  }
  return out;
}

std::string hashText(const std::string& text) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char ch : text) {
    h ^= ch;
    h *= 0x100000001b3ULL;
  }
  return fmt::format("{:016x}", h);
}

std::string schemaHelp() {
  struct Row {
    std::string key, type, unit, def, range, desc;
  };
  std::vector<Row> rows{{"KEY", "TYPE", "UNIT", "DEFAULT", "RANGE", "DESCRIPTION"}};
  for (const auto& k : schema::keys()) {
    const Section* s = schema::findSection(k.section);
    const bool array = s && s->kind == SectionKind::ArrayOfTables;
    const std::string range = schema::rangeText(k);
    rows.push_back({array ? fmt::format("{}[i].{}", k.section, k.name) : k.path(),
                    schema::typeName(k.type), k.unit[0] ? k.unit : "-", schema::defaultText(k),
                    range.empty() ? "-" : range, k.description});
  }
  std::size_t w[5] = {0, 0, 0, 0, 0};
  for (const auto& r : rows) {
    w[0] = std::max(w[0], r.key.size());
    w[1] = std::max(w[1], r.type.size());
    w[2] = std::max(w[2], r.unit.size());
    w[3] = std::max(w[3], r.def.size());
    w[4] = std::max(w[4], r.range.size());
  }
  std::string out = "Scene file keys (TOML, SI units; \"1\" = dimensionless):\n\n";
  for (const auto& r : rows)
    out += fmt::format("  {:<{}}  {:<{}}  {:<{}}  {:<{}}  {:<{}}  {}\n", r.key, w[0], r.type, w[1],
                       r.unit, w[2], r.def, w[3], r.range, w[4], r.desc);
  out +=
      "\nSections: [container] is optional (its min and max are required when present);\n"
      "[[fluid]] appears one or more times (zero when an [[emitter]] brings the water),\n"
      "[[obstacle]] and [[emitter]] zero or more times. An emitter needs radius or width and\n"
      "height, and speed or volume_flow_rate.\n"
      "Override any key with --set section.key=value (TOML value; a bare word is a string),\n"
      "e.g. --set time.end=2 --set sph.kernel=wendland_c2 --set fluid[0].velocity=[1,0,0]\n";
  return out;
}

}  // namespace sph
