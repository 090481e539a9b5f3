// The scene schema: one table of every scene key (section.key) with its type, unit, default,
// range, description and how it is stored into SceneConfig. config.cpp checks TOML against it,
// fills SceneConfig through it, writes the resolved scene and the --help table from it.
// Nothing here depends on toml++.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "core/scene_config.h"

namespace sph::schema {

enum class Type {
  Number,   // double; TOML integers are accepted
  Integer,  // TOML integer only
  Bool,
  String,      // free text
  Enum,        // string from `allowed`
  Vec3,        // array of three numbers
  StringList,  // array of strings, each from `allowed` (any string when `allowed` is empty)
};

enum class SectionKind {
  Table,          // [name]; absent = all defaults (its required keys still required)
  OptionalTable,  // [name]; absent = not present at all (e.g. has_container = false)
  ArrayOfTables,  // [[name]], between min_count and unlimited elements
};

// A numeric interval with inclusive or exclusive ends; an end may be absent.
struct Range {
  bool has_lo = false;
  bool lo_inclusive = true;
  double lo = 0.0;
  bool has_hi = false;
  bool hi_inclusive = true;
  double hi = 0.0;

  bool any() const { return has_lo || has_hi; }
  bool contains(double v) const;
  std::string text() const;  // "[0, 1]", "(0, 1e+06]", "[0, inf)", "" when unbounded
};

Range closed(double lo, double hi);      // [lo, hi]
Range openClosed(double lo, double hi);  // (lo, hi]
Range closedOpen(double lo, double hi);  // [lo, hi)
Range atLeast(double lo);                // [lo, inf)

// A typed value passing between TOML and SceneConfig; only the member for the key's type is used.
struct Value {
  double number = 0.0;
  long long integer = 0;
  bool boolean = false;
  std::string text;
  Vec3d vec{0, 0, 0};
  std::vector<std::string> list;
};

// `index` selects the element for keys of an array-of-tables section (the vector is already
// sized by the caller); it is ignored elsewhere.
using Setter = void (*)(SceneConfig&, std::size_t index, const Value&);
using Getter = Value (*)(const SceneConfig&, std::size_t index);

struct Section {
  const char* name;
  SectionKind kind;
  std::size_t min_count;  // ArrayOfTables only
  const char* description;
};

struct Key {
  const char* section;
  const char* name;
  Type type;
  const char* unit;          // SI unit, "1" for dimensionless, "" for non-numeric keys
  bool required;             // required (within its table, if the table is optional/array)
  const char* default_note;  // shown instead of the default value in help (nullptr: the value)
  Range range;
  std::vector<std::string> allowed;  // Enum / StringList
  const char* description;
  Setter set;
  Getter get;

  std::string path() const;  // "section.name"
};

const std::vector<Section>& sections();  // in the order of the resolved TOML
const std::vector<Key>& keys();          // grouped by section, in section order
const Section* findSection(std::string_view name);
const Key* findKey(std::string_view section, std::string_view name);
std::vector<const Key*> keysOf(std::string_view section);

// A SceneConfig holding every default, with one default fluid and obstacle element so that
// getters of array sections can be called with index 0.
SceneConfig defaultsForHelp();

std::string typeName(Type t);                   // "number", "integer", "vec3", ...
std::string typeDescription(const Key& k);      // "number (s)", "vec3 [x, y, z] of numbers (m)"
std::string formatDouble(double v);             // exact round trip; always a TOML float literal
std::string quoteString(const std::string& s);  // TOML basic string with escapes
std::string formatValue(const Key& k, const Value& v);  // TOML literal for the key's type
std::string join(const std::vector<std::string>& items, const std::string& sep);
std::string rangeText(const Key& k);    // range or allowed values, "" when unconstrained
std::string defaultText(const Key& k);  // "required", the default note, or the default value

}  // namespace sph::schema
