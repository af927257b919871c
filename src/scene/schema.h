// The one table of scene keys (SPEC section 10): path, JSON type, unit, default, allowed
// range or enum values, when the key is valid, and its meaning. The loader validates against
// it (unknown keys, wrong types, out-of-range values, keys of another terrain/shape/motion
// type) and fills its defaults; `terracut keys` and docs/scene_keys.md are generated from it,
// so the documentation cannot drift from the loader.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace terracut::schema {

enum class Kind {
  Object,       ///< nested object of further keys
  ObjectArray,  ///< array of objects; element keys are listed under "path[]."
  Number,
  Integer,
  Boolean,
  String,
  Path,         ///< file path, relative to the scene file's directory
  Enum,         ///< string from `choices`
  Vec2,         ///< [x, y]
  Vec3,         ///< [x, y, z]
  Vec4,         ///< [w, x, y, z] (quaternions)
};

struct Key {
  std::string path;                   ///< schema path; "[]" marks array elements ("tool.motion.joints[].axis")
  Kind kind = Kind::Number;
  std::string unit;                   ///< "m", "deg", "N/m^3", ... ; empty when dimensionless
  nlohmann::json default_value;       ///< filled in when absent; null: no constant default
  std::string default_text;           ///< docs text when the default is not a constant
  bool has_range = false;             ///< numbers and vector components; ObjectArray: lo = minimum count
  double lo = 0.0, hi = 0.0;
  bool lo_open = false, hi_open = false;
  std::vector<std::string> choices;   ///< Enum values
  std::string when_key;               ///< discriminator ("terrain.type"); empty: always valid
  std::vector<std::string> when_values;
  bool required = false;              ///< must be present when valid (no default)
  std::string description;

  std::string parent() const;         ///< schema path of the enclosing object ("" at top level)
  std::string name() const;           ///< last path component
};

/// Every key, in documentation order.
const std::vector<Key>& keys();
/// The key with this schema path, or nullptr.
const Key* find(const std::string& schema_path);

/// Strict check of a scene document against the table; throws SceneError naming the key
/// path (array elements as "tool.motion.joints[1].axis"): unknown key (with a "did you mean"
/// suggestion), wrong JSON type, out of range, enum value not allowed, key of a type other
/// than the chosen one, missing required key, conflicting pose alternatives.
void validate(const nlohmann::json& doc);

/// "unknown key (did you mean 'width'?)" for a name not among the keys of `schema_parent`.
std::string unknownKeyMessage(const std::string& schema_parent, const std::string& name);

/// Insert every absent key that has a constant default and is valid for the chosen types.
void fillDefaults(nlohmann::json& doc);

/// Value of the discriminator `when_key` (a path without arrays): the document's or the
/// table's default.
std::string discriminator(const nlohmann::json& doc, const std::string& when_key);

/// Documentation of the table: markdown (docs/scene_keys.md) and plain text (terminal).
std::string markdown();
std::string plainText();

/// Shortest decimal that reads back as x ("35", "0.05", "1e+06").
std::string formatNumber(double x);

}  // namespace terracut::schema
