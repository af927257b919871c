// The one table of scene keys (docs/model.md section 10): path, JSON type, unit, allowed range or enum
// values, when the key is valid, its meaning, and its binding to the Scene member that holds
// it. Everything else is generated from the rows: validation (unknown keys, wrong types,
// out-of-range values, keys of another terrain/shape/motion type), the defaults (read from
// a default-constructed Scene through the binding, so the struct's member initialiser is the
// only default), reading (scene.cpp fromJson), writing (scene.resolved.json), `terracut keys`
// and docs/scene_keys.md. Adding a key is one row plus its struct member.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace terracut {
struct Scene;
}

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
  /// The value as a file writes it (degrees for `_deg` keys), from the scene; empty: the key
  /// is not written by resolvedJson (pose alternatives, array element keys).
  std::function<nlohmann::json(const Scene&)> get;
  /// Store a validated value into the scene (radians for `_deg` keys; asset paths made
  /// absolute against base_dir); may throw SceneError for checks across keys. An Object row
  /// with a setter reads its whole object. Empty: read by an enclosing row.
  std::function<void(Scene&, const nlohmann::json&, const std::string& base_dir)> set;
  /// A default that depends on other keys (default_text says which): run when the key is
  /// absent, after the rows before it were read.
  std::function<void(Scene&)> derive;

  std::string parent() const;         ///< schema path of the enclosing object ("" at top level)
  std::string name() const;           ///< last path component
};

/// Every key, in documentation order.
const std::vector<Key>& keys();
/// The key with this schema path, or nullptr.
const Key* find(const std::string& schema_path);

/// The key applies to the document (its `when` discriminator, or the table's default,
/// has one of when_values).
bool applies(const Key& k, const nlohmann::json& doc);
/// The key applies to the scene (its discriminator key's value in the scene).
bool applies(const Key& k, const Scene& scene);
/// The key is an array element's ("[]" in its path).
bool isElement(const Key& k);

/// Degrees <-> radians, the one conversion of every `_deg` key. degFromRad returns the degree
/// value that radFromDeg maps back to exactly r (one exists for every angle read from a
/// file), the shortest in decimal among the candidates, so that 35 deg is written as 35.
double radFromDeg(double deg);
double degFromRad(double rad);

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

/// Every number of a scene is within +-kMaxMagnitude (checked for each number read, and for
/// derived defaults that could exceed it): a product of two such numbers is still finite, so
/// no input can overflow a force, a volume or a pose into inf or null.
inline constexpr double kMaxMagnitude = 1e12;

}  // namespace terracut::schema
