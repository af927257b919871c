// Validation, default filling and documentation driven by the key table of
// schema_table.cpp. Concrete paths in messages write array elements as "joints[1]".
#include "scene/schema.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "scene/scene.h"

namespace terracut::schema {

std::string Key::parent() const {
  const auto dot = path.rfind('.');
  return dot == std::string::npos ? std::string() : path.substr(0, dot);
}

std::string Key::name() const {
  const auto dot = path.rfind('.');
  return dot == std::string::npos ? path : path.substr(dot + 1);
}

namespace {

const std::map<std::string, const Key*>& byPath() {
  static const std::map<std::string, const Key*> index = [] {
    std::map<std::string, const Key*> m;
    for (const Key& k : keys()) m[k.path] = &k;
    return m;
  }();
  return index;
}

// Keys directly inside the object with schema path `parent`, in table order.
const std::vector<const Key*>& children(const std::string& parent) {
  static const std::map<std::string, std::vector<const Key*>> index = [] {
    std::map<std::string, std::vector<const Key*>> m;
    for (const Key& k : keys()) m[k.parent()].push_back(&k);
    return m;
  }();
  static const std::vector<const Key*> none;
  const auto it = index.find(parent);
  return it == index.end() ? none : it->second;
}

std::string join(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}

// True when v nests deeper than `limit` (iterative: a deep document must not recurse).
bool deeperThan(const nlohmann::json& v, size_t limit) {
  std::vector<std::pair<const nlohmann::json*, size_t>> todo = {{&v, 0}};
  while (!todo.empty()) {
    const auto [node, depth] = todo.back();
    todo.pop_back();
    if (!node->is_structured()) continue;
    if (depth >= limit) return true;
    for (const auto& child : *node) todo.push_back({&child, depth + 1});
  }
  return false;
}

std::string shortDump(const nlohmann::json& v) {
  // dump() recurses: a document given programmatically may nest arbitrarily deep.
  if (deeperThan(v, 16)) return v.is_array() ? "[...]" : "{...}";
  std::string s = v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

std::string quoted(const std::vector<std::string>& values, const char* sep) {
  std::string s;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) s += sep;
    s += "\"" + values[i] + "\"";
  }
  return s;
}

std::string expectation(const Key& k) {
  switch (k.kind) {
    case Kind::Object: return "an object";
    case Kind::ObjectArray: return "an array of objects";
    case Kind::Number: return "a number";
    case Kind::Integer: return "an integer";
    case Kind::Boolean: return "true or false";
    case Kind::String: return "a string";
    case Kind::Path: return "a file path (non-empty string)";
    case Kind::Enum: return "one of " + quoted(k.choices, ", ");
    case Kind::Vec2: return "an array of 2 numbers";
    case Kind::Vec3: return "an array of 3 numbers";
    case Kind::Vec4: return "an array of 4 numbers";
  }
  return "?";
}

std::string rangeText(const Key& k) {
  if (!k.has_range) return "";
  auto bound = [](double x) { return std::isinf(x) ? std::string(x > 0 ? "inf" : "-inf")
                                                   : formatNumber(x); };
  return std::string(k.lo_open ? "(" : "[") + bound(k.lo) + ", " + bound(k.hi) +
         (k.hi_open ? ")" : "]");
}

bool inRange(const Key& k, double x) {
  if (!k.has_range) return true;
  const bool lo_ok = k.lo_open ? x > k.lo : x >= k.lo;
  const bool hi_ok = k.hi_open ? x < k.hi : x <= k.hi;
  return lo_ok && hi_ok;
}

// Levenshtein distance, for "did you mean" suggestions.
size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string unknownKeyMessage(const std::string& schema_parent, const std::string& name) {
  std::string best;
  size_t best_d = 3;  // suggest only close misspellings
  std::vector<std::string> names;
  for (const Key* c : children(schema_parent)) {
    names.push_back(c->name());
    // "phi" for "phi_deg", "rate" for "rate_deg_s": the unit suffix was left out.
    const bool unit_dropped = c->name().rfind(name + "_", 0) == 0;
    const size_t d = unit_dropped ? 0 : editDistance(name, c->name());
    if (d < best_d && d < c->name().size()) {
      best_d = d;
      best = c->name();
    }
  }
  // An empty name has no path of its own to show ("error: unknown key" at the top level).
  std::string msg = name.empty() ? "unknown key \"\" (an empty name)" : "unknown key";
  if (!best.empty()) {
    msg += " (did you mean '" + best + "'?)";
  } else {
    std::string list;
    for (size_t i = 0; i < names.size(); ++i) list += (i ? ", " : "") + names[i];
    msg += " (valid here: " + list + ")";
  }
  return msg;
}

namespace {

[[noreturn]] void unknownKey(const std::string& schema_parent, const std::string& concrete,
                             const std::string& name) {
  throw SceneError(concrete, unknownKeyMessage(schema_parent, name));
}

void checkMagnitude(const std::string& path, const nlohmann::json& v, const std::string& what) {
  if (!(std::abs(v.get<double>()) <= kMaxMagnitude)) {
    throw SceneError(path, what + shortDump(v) + " exceeds 1e12 in magnitude, the limit of every scene number");
  }
}

void checkNumber(const Key& k, const std::string& path, const nlohmann::json& v) {
  if (!inRange(k, v.get<double>())) {
    throw SceneError(path, shortDump(v) + " is outside " + rangeText(k));
  }
  checkMagnitude(path, v, "");
}

void checkLeaf(const Key& k, const std::string& path, const nlohmann::json& v) {
  auto wrong = [&] { throw SceneError(path, "expected " + expectation(k) + ", got " + shortDump(v)); };
  switch (k.kind) {
    case Kind::Number:
      if (!v.is_number()) wrong();
      checkNumber(k, path, v);
      break;
    case Kind::Integer:
      if (!v.is_number()) wrong();
      if (!v.is_number_integer() && std::floor(v.get<double>()) != v.get<double>()) wrong();
      checkNumber(k, path, v);
      break;
    case Kind::Boolean:
      if (!v.is_boolean()) wrong();
      break;
    case Kind::String:
      if (!v.is_string()) wrong();
      break;
    case Kind::Path:
      if (!v.is_string() || v.get<std::string>().empty()) wrong();
      break;
    case Kind::Enum:
      if (!v.is_string()) wrong();
      if (std::find(k.choices.begin(), k.choices.end(), v.get<std::string>()) == k.choices.end()) {
        throw SceneError(path, shortDump(v) + " is not one of " + quoted(k.choices, ", "));
      }
      break;
    case Kind::Vec2:
    case Kind::Vec3:
    case Kind::Vec4: {
      const size_t n = k.kind == Kind::Vec2 ? 2 : (k.kind == Kind::Vec3 ? 3 : 4);
      if (!v.is_array() || v.size() != n) wrong();
      for (size_t i = 0; i < n; ++i) {
        if (!v[i].is_number()) wrong();
        if (!inRange(k, v[i].get<double>())) {
          throw SceneError(path, "component " + std::to_string(i) + " of " + shortDump(v) +
                                     " is outside " + rangeText(k));
        }
        checkMagnitude(path, v[i], "component " + std::to_string(i) + ": ");
      }
      break;
    }
    case Kind::Object:
    case Kind::ObjectArray:
      break;
  }
}

bool validFor(const Key& k, const nlohmann::json& root) { return applies(k, root); }

/// A key that its discriminator (`k.when_key`, an enumeration such as terrain.type) rules out:
/// when the discriminator's own value is not one of its choices, that value is the fault, so
/// it is reported at its own key (checkLeaf throws); a bad terrain.type was reported as
/// terrain.height "only valid when ..." (the sibling read first).
void checkDiscriminator(const Key& k, const nlohmann::json& root) {
  const Key* d = find(k.when_key);
  if (!d || d->kind != Kind::Enum) return;
  const nlohmann::json* node = &root;
  std::stringstream ss(k.when_key);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (!node->is_object() || !node->contains(part)) return;  // absent: its default applies
    node = &(*node)[part];
  }
  checkLeaf(*d, k.when_key, *node);
}

void validateObject(const nlohmann::json& obj, const std::string& schema_prefix,
                    const std::string& concrete_prefix, const nlohmann::json& root) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    const std::string sp = join(schema_prefix, it.key());
    const std::string cp = join(concrete_prefix, it.key());
    const Key* k = find(sp);
    if (!k) unknownKey(schema_prefix, cp, it.key());
    if (!validFor(*k, root)) {
      checkDiscriminator(*k, root);
      throw SceneError(cp, "only valid when " + k->when_key + " is " +
                               quoted(k->when_values, " or ") + " (it is \"" +
                               discriminator(root, k->when_key) + "\")");
    }
    const nlohmann::json& v = it.value();
    if (k->kind == Kind::Object) {
      if (!v.is_object()) throw SceneError(cp, "expected an object, got " + shortDump(v));
      validateObject(v, sp, cp, root);
    } else if (k->kind == Kind::ObjectArray) {
      if (!v.is_array()) throw SceneError(cp, "expected an array of objects, got " + shortDump(v));
      if (k->has_range && static_cast<double>(v.size()) < k->lo) {
        throw SceneError(cp, "needs at least " + formatNumber(k->lo) + " element(s)");
      }
      for (size_t i = 0; i < v.size(); ++i) {
        const std::string ei = cp + "[" + std::to_string(i) + "]";
        if (!v[i].is_object()) throw SceneError(ei, "expected an object, got " + shortDump(v[i]));
        validateObject(v[i], sp + "[]", ei, root);
      }
    } else {
      checkLeaf(*k, cp, v);
    }
  }
  // Required keys of this object.
  for (const Key* c : children(schema_prefix)) {
    if (c->required && validFor(*c, root) && !obj.contains(c->name())) {
      throw SceneError(join(concrete_prefix, c->name()), "missing required key");
    }
  }
  // Pose alternatives exclude each other.
  if (schema_prefix.size() >= 4 && schema_prefix.compare(schema_prefix.size() - 4, 4, "pose") == 0) {
    const bool vectors = obj.contains("normal") || obj.contains("width_axis");
    const bool rpy = obj.contains("rpy_deg");
    const bool quat = obj.contains("quat");
    if (int(vectors) + int(rpy) + int(quat) > 1) {
      throw SceneError(join(concrete_prefix, rpy ? "rpy_deg" : "quat"),
                       "give the orientation once: normal/width_axis, rpy_deg or quat");
    }
  }
}

void fillObject(nlohmann::json& obj, const std::string& schema_prefix, const nlohmann::json& root) {
  for (const Key* c : children(schema_prefix)) {
    if (!validFor(*c, root)) continue;
    const std::string name = c->name();
    if (c->kind == Kind::Object) {
      if (!obj.contains(name)) {
        // Keyframe poses inherit tool.pose in the loader: leave them absent.
        if (!c->default_text.empty()) continue;
        obj[name] = nlohmann::json::object();
      }
      fillObject(obj[name], c->path, root);
    } else if (c->kind == Kind::ObjectArray) {
      if (!obj.contains(name)) continue;  // required ones were checked by validate()
      for (auto& e : obj[name]) fillObject(e, c->path + "[]", root);
    } else if (!obj.contains(name) && !c->default_value.is_null()) {
      obj[name] = c->default_value;
    }
  }
}

std::string kindName(Kind k) {
  switch (k) {
    case Kind::Object: return "object";
    case Kind::ObjectArray: return "array of objects";
    case Kind::Number: return "number";
    case Kind::Integer: return "integer";
    case Kind::Boolean: return "boolean";
    case Kind::String: return "string";
    case Kind::Path: return "file path";
    case Kind::Enum: return "string enum";
    case Kind::Vec2: return "[x, y]";
    case Kind::Vec3: return "[x, y, z]";
    case Kind::Vec4: return "[w, x, y, z]";
  }
  return "?";
}

std::string docValue(const nlohmann::json& v) {
  if (v.is_number()) return formatNumber(v.get<double>());
  if (v.is_string()) return "\"" + v.get<std::string>() + "\"";
  if (v.is_array()) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + docValue(v[i]);
    return s + "]";
  }
  return v.dump();
}

std::string defaultText(const Key& k) {
  if (!k.default_value.is_null()) return docValue(k.default_value);
  if (!k.default_text.empty()) return k.default_text;
  if (k.required) return "required";
  return "";
}

std::string allowedText(const Key& k) {
  if (k.kind == Kind::Enum) return quoted(k.choices, ", ");
  if (k.kind == Kind::ObjectArray && k.has_range) return ">= " + formatNumber(k.lo) + " elements";
  return rangeText(k);
}

std::string fullDescription(const Key& k) {
  std::string d = k.description;
  if (!k.when_key.empty()) {
    d += " Only when " + k.when_key + " is " + quoted(k.when_values, " or ") + ".";
  }
  return d;
}

std::string cell(std::string s) {
  std::string out;
  for (char ch : s) {
    if (ch == '|') out += "\\|";
    else out += ch;
  }
  return out;
}

std::string section(const Key& k) {
  const auto dot = k.path.find('.');
  if (dot != std::string::npos) return k.path.substr(0, dot);
  return k.kind == Kind::Object ? k.path : std::string();
}

}  // namespace

bool applies(const Key& k, const nlohmann::json& doc) {
  if (k.when_key.empty()) return true;
  const std::string d = discriminator(doc, k.when_key);
  return std::find(k.when_values.begin(), k.when_values.end(), d) != k.when_values.end();
}

bool applies(const Key& k, const Scene& scene) {
  if (k.when_key.empty()) return true;
  const Key* w = find(k.when_key);
  const nlohmann::json d = w && w->get ? w->get(scene) : nlohmann::json();
  return d.is_string() &&
         std::find(k.when_values.begin(), k.when_values.end(), d.get<std::string>()) != k.when_values.end();
}

bool isElement(const Key& k) { return k.path.find("[]") != std::string::npos; }

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
}

double radFromDeg(double d) { return d * kDegToRad; }

double degFromRad(double r) {
  const double y = r / kDegToRad;
  double best = y;
  size_t best_len = radFromDeg(y) == r ? formatNumber(y).size() : 1000;
  double up = y, down = y;
  for (int i = 0; i < 8; ++i) {
    up = std::nextafter(up, HUGE_VAL);
    down = std::nextafter(down, -HUGE_VAL);
    for (const double c : {up, down}) {
      if (radFromDeg(c) != r) continue;
      const size_t len = formatNumber(c).size();
      if (len < best_len) {
        best = c;
        best_len = len;
      }
    }
  }
  return best;
}

const Key* find(const std::string& schema_path) {
  const auto it = byPath().find(schema_path);
  return it == byPath().end() ? nullptr : it->second;
}

std::string discriminator(const nlohmann::json& doc, const std::string& when_key) {
  const nlohmann::json* node = &doc;
  std::stringstream ss(when_key);
  std::string part;
  bool found = true;
  while (std::getline(ss, part, '.')) {
    if (!node->is_object() || !node->contains(part)) {
      found = false;
      break;
    }
    node = &(*node)[part];
  }
  if (found && node->is_string()) return node->get<std::string>();
  const Key* k = find(when_key);
  return k && k->default_value.is_string() ? k->default_value.get<std::string>() : std::string();
}

void validate(const nlohmann::json& doc) {
  if (!doc.is_object()) throw SceneError("", "a scene file must hold a JSON object, got " + shortDump(doc));
  validateObject(doc, "", "", doc);
}

void fillDefaults(nlohmann::json& doc) {
  const nlohmann::json root = doc;  // discriminators are read from the unfilled document
  fillObject(doc, "", root);
}

std::string formatNumber(double x) {
  char buf[40];
  if (std::floor(x) == x && std::abs(x) < 1e7) {  // whole numbers as integers: 180, not 1.8e+02
    std::snprintf(buf, sizeof buf, "%.0f", x);
    return buf;
  }
  for (int prec = 1; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

std::string markdown() {
  std::ostringstream out;
  out << "# Scene file keys\n\n"
         "Generated by `terracut keys --markdown` from the key table in "
         "`src/scene/schema_table.cpp`; do not edit by hand. The loader validates against the "
         "same table, and `tests/scene/test_scene_docs.cpp` fails when this file is stale "
         "(regenerate: `terracut keys --markdown > docs/scene_keys.md`).\n\n"
         "Conventions (docs/model.md sections 1 and 10):\n\n"
         "- SI units. Angles carry a `_deg` suffix in files and are degrees there (radians in "
         "the code); `angular_velocity` is in rad/s.\n"
         "- Unknown keys, duplicate keys, wrong types, out-of-range values and keys of a "
         "`type` other than the chosen one are errors that name the key path.\n"
         "- Vectors are arrays; enums are strings; file paths are relative to the scene "
         "file's directory and must exist.\n"
         "- `terracut run SCENE.json --set key.path=value` overrides any key before "
         "validation (the value is parsed as JSON, else taken as a string; a string key takes "
         "the text unless it is a JSON string, and refuses an object or an array; an object "
         "value replaces the whole object, whose other keys then take their defaults: "
         "`--set 'grid={\"dx\":0.2}'` drops the file's grid.min and grid.max); array elements "
         "by index: `--set tool.motion.joints.0.pivot=[0,0,2]`.\n"
         "- `key[]` rows are the keys of each element of the array `key`.\n"
         "- Limits (so that no input can overflow a computed quantity): every number is "
         "within +-1e12; a run takes at most 10^7 steps (ceil(duration / dt)); the grid has "
         "2 to 10^6 vertices per axis (grid.dx against grid.max - grid.min); the tool is cut "
         "into at most 10^5 slices (cutting.slice_width against its width); a frame has at "
         "most 4096 x 4096 pixels; `terracut run` refuses a scene whose estimated memory "
         "exceeds `--max-memory`.\n"
         "- The run writes every key with its value (defaults filled in) to "
         "`scene.resolved.json`, which loads back to the same scene.\n";
  std::string current = "\x01";
  for (const Key& k : keys()) {
    const std::string sec = section(k);
    if (sec != current) {
      current = sec;
      out << "\n## " << (sec.empty() ? "Top level" : "`" + sec + "`") << "\n\n";
      if (!sec.empty()) out << cell(find(sec)->description) << "\n\n";
      out << "| Key | Type | Unit | Default | Allowed | Description |\n"
             "|---|---|---|---|---|---|\n";
    }
    if (k.path == sec) continue;  // the section's own object row is its heading
    out << "| `" << k.path << "` | " << kindName(k.kind) << " | " << cell(k.unit) << " | "
        << cell(defaultText(k)) << " | " << cell(allowedText(k)) << " | "
        << cell(fullDescription(k)) << " |\n";
  }
  return out.str();
}

std::string plainText() {
  std::ostringstream out;
  for (const Key& k : keys()) {
    out << k.path << "  (" << kindName(k.kind);
    if (!k.unit.empty()) out << ", " << k.unit;
    out << ")";
    const std::string def = defaultText(k);
    if (!def.empty()) out << "  default: " << def;
    const std::string allowed = allowedText(k);
    if (!allowed.empty()) out << "  allowed: " << allowed;
    out << "\n    " << fullDescription(k) << "\n";
  }
  return out.str();
}

}  // namespace terracut::schema
