// Scene loading: parse (duplicate keys rejected), apply --set overrides, validate against the
// key table (scene/schema.h), fill defaults, then store every value through its row's
// binding (degrees -> radians, asset paths -> absolute, checks across keys). resolvedJson()
// is the inverse through the same rows, exact: loadSceneJson(resolvedJson(s)) == s bit for bit.
#include "scene/scene.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/file_read.h"
#include "levelset/sparse_grid.h"
#include "scene/json_text_check.h"
#include "scene/schema.h"

namespace terracut {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

// ---- duplicate keys ----------------------------------------------------------------------

// nlohmann keeps the last of duplicate keys. A SAX pass over the text (no document built)
// sees every key, so a stack of the keys seen per open object catches them (and tracks the
// path for the message); the document is then parsed without a callback. nlohmann's callback
// parser, used before, scans an array's elements at the end of each object in it: quadratic,
// 149 s for a scene of 10^6 keyframes (48 MiB), 2.3 s for 10^5.
class DuplicateKeyCheck : public nlohmann::json_sax<json> {
 public:
  bool null() override { return elementDone(); }
  bool boolean(bool) override { return elementDone(); }
  bool number_integer(number_integer_t) override { return elementDone(); }
  bool number_unsigned(number_unsigned_t) override { return elementDone(); }
  bool number_float(number_float_t, const string_t&) override { return elementDone(); }
  bool string(string_t&) override { return elementDone(); }
  bool binary(binary_t&) override { return elementDone(); }
  bool start_object(std::size_t) override {
    frames_.push_back({true, {}, {}, 0});
    return true;
  }
  bool key(string_t& k) override {
    Frame& f = frames_.back();
    if (!f.keys.insert(k).second) throw SceneError(path(k), "duplicate key");
    f.key = k;
    return true;
  }
  bool end_object() override { return endStructure(); }
  bool start_array(std::size_t) override {
    frames_.push_back({false, {}, {}, 0});
    return true;
  }
  bool end_array() override { return endStructure(); }
  // A syntax error stops this pass; the parse that follows reports it with its position.
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }

 private:
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;   ///< object: the key being parsed
    size_t count;      ///< array: elements completed
  };
  bool endStructure() {
    frames_.pop_back();
    return elementDone();
  }
  bool elementDone() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().count;
    return true;
  }
  std::string path(const std::string& last) const {
    std::string p;
    for (size_t i = 0; i + 1 < frames_.size(); ++i) {
      const Frame& f = frames_[i];
      p = f.object ? (p.empty() ? f.key : p + "." + f.key) : index(p, f.count);
    }
    return p.empty() ? last : p + "." + last;
  }
  std::vector<Frame> frames_;
};

// ---- overrides ---------------------------------------------------------------------------

bool isIndex(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

// An array index of a --set path; at most 7 digits (no scene array is that long), so that an
// absurd index is a message naming it rather than a std::stoul overflow.
size_t indexValue(const std::string& shown, const std::string& p) {
  if (p.size() > 7) throw SceneError(shown, "--set: index " + p.substr(0, 24) + (p.size() > 24 ? "..." : "") + " is too large");
  return size_t(std::stoul(p));
}

// Apply one "key.path=value" to the document before validation. "a.b[2].c" and "a.b.2.c"
// both address array elements; one element past the end appends one.
void applyOverride(json& doc, const std::string& text) {
  // Keys and string values end up in messages and in scene.resolved.json, whose writer throws
  // on invalid UTF-8 (found by fuzzing: fuzz/regressions/set_parser/).
  try {
    (void)json(text).dump();
  } catch (const json::type_error&) {
    throw SceneError("", "--set: the text is not valid UTF-8");
  }
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw SceneError("", "--set expects key.path=value, got \"" + text + "\"");
  }
  std::string path = text.substr(0, eq);
  const std::string raw = text.substr(eq + 1);
  for (char& ch : path) {
    if (ch == '[') ch = '.';
  }
  std::erase(path, ']');
  // getline drops a last empty part: "dt." set dt (".dt" and "grid..dx" were refused).
  if (path.empty() || path.back() == '.') throw SceneError(text.substr(0, eq), "--set: empty path component");
  std::vector<std::string> parts;
  {
    std::stringstream ss(path);
    std::string part;
    while (std::getline(ss, part, '.')) parts.push_back(part);
  }
  const std::string shown = text.substr(0, eq);
  // Walk the schema and the document together.
  std::string sp;
  const schema::Key* key = nullptr;
  json* node = &doc;
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string& p = parts[i];
    const bool last = i + 1 == parts.size();
    if (p.empty()) throw SceneError(shown, "--set: empty path component");
    if (key && key->kind == schema::Kind::ObjectArray) {
      if (!isIndex(p)) throw SceneError(shown, "--set: " + key->path + " is an array: expected an index, got '" + p + "'");
      const size_t idx = indexValue(shown, p);
      if (!node->is_array()) *node = json::array();
      if (idx > node->size()) {
        throw SceneError(shown, "--set: index " + p + " is past the end (the array has " +
                                    std::to_string(node->size()) + " elements)");
      }
      if (idx == node->size()) node->push_back(json::object());
      sp += "[]";
      node = &(*node)[idx];
      key = nullptr;  // now inside an element object
      continue;
    }
    if (key && (key->kind == schema::Kind::Vec2 || key->kind == schema::Kind::Vec3 ||
                key->kind == schema::Kind::Vec4) && last && isIndex(p)) {
      // One component of a vector: the vector must already be there (from the file).
      const size_t idx = indexValue(shown, p);
      if (!node->is_array() || idx >= node->size()) {
        throw SceneError(shown, "--set: no component " + p + " to set; give the whole vector");
      }
      sp = "";  // marks a component assignment
      node = &(*node)[idx];
      key = nullptr;
      break;
    }
    if (key && key->kind != schema::Kind::Object) {
      throw SceneError(shown, "--set: " + key->path + " has no keys inside it");
    }
    const std::string next = sp.empty() ? p : sp + "." + p;
    const schema::Key* k = schema::find(next);
    if (!k) throw SceneError(shown, "--set: " + schema::unknownKeyMessage(sp, p));
    if (!node->is_object()) *node = json::object();
    node = &(*node)[p];  // creates intermediate objects (and the target) as needed
    sp = next;
    key = k;
  }
  // The value: JSON if it parses, else the text itself; string keys always take the text
  // unless it is a JSON string ("--set name=123" names the scene "123").
  checkJsonText(raw, "--set " + shown);
  json value = json::parse(raw, nullptr, false);
  const bool string_key = key && (key->kind == schema::Kind::String ||
                                  key->kind == schema::Kind::Path || key->kind == schema::Kind::Enum);
  // A JSON object or array for a string key is no name or path but a mistake (a plan's run
  // {"name": {"a": 1}} named its scene '{"a":1}'; in a file it is "expected a string"). Quoted
  // as a JSON string the text is still taken.
  if (string_key && (value.is_object() || value.is_array()))
    throw SceneError(shown, "--set: expected a string, got " + raw + " (give it as a JSON string to keep this text)");
  if (value.is_discarded() || (string_key && !value.is_string())) value = raw;
  *node = value;
}

// ---- conversion: generated from the key table -------------------------------------------

// The value at a schema path without arrays ("tool.shape.width"), or null.
const json* at(const json& doc, const std::string& path) {
  const json* node = &doc;
  std::stringstream ss(path);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (!node->is_object() || !node->contains(part)) return nullptr;
    node = &(*node)[part];
  }
  return node;
}

// Checks across keys that keep every derived quantity representable (docs/scene_keys.md,
// "Limits"): the step count, vertices per grid axis, slices across the tool, frame size.
}  // namespace

void checkSliceWidth(const Scene& s, double tool_width, const std::string& what) {
  const std::string tool = schema::formatNumber(tool_width) + " m wide tool" + what;
  // A slice is a strip across the tool. A tool narrower than a slice lies in two slices whose
  // mid-planes, at +-w_s / 2 from its centre, are where their slope lines are probed and
  // marched: beyond twice the tool's width they lie more than half its width beside it (a
  // buried 1 m plate gave no force at all with 2.5 m slices, whose probes left the grid, and
  // 14.3 kN instead of 15.7 at 2.05 m; up to 2 m the force was the same). A narrow tine with
  // the default 0.1 m slices (twice a 5 cm width) still runs.
  if (s.cutting.slice_width > 2.0 * tool_width) {
    throw SceneError("cutting.slice_width", schema::formatNumber(s.cutting.slice_width) + " m is more than twice the " + tool +
                                                "; at most twice its width");
  }
  if (tool_width / s.cutting.slice_width > double(kMaxSlices)) {
    throw SceneError("cutting.slice_width", schema::formatNumber(s.cutting.slice_width) + " m cuts the " + tool + " into more than " +
                                                std::to_string(kMaxSlices) + " slices");
  }
}

namespace {

void checkRepresentable(const Scene& s) {
  (void)s.stepCount();  // throws above kMaxSteps
  // A particle of no mass is a static body to Bullet (they left the grid in a run of weightless
  // soil); 0 is kept for scenes without particles, so that their scene.resolved.json, which
  // holds the derived default, loads back.
  if (s.particles.enabled && !(s.particles.density > 0.0)) {
    throw SceneError("particles.density", schema::formatNumber(s.particles.density) +
                                              " kg/m^3 with particles enabled: a particle needs a mass; set "
                                              "particles.density > 0 (its default, soil.gamma / |gravity|, is 0 "
                                              "for weightless soil) or particles.enabled = false");
  }
  // The derived default soil.gamma / |gravity| meets no range check of its own: a gravity of
  // 1e-9 m/s^2 gave 1.8e13 kg/m^3, which scene.resolved.json then holds and its loading
  // refuses (every number within 1e12).
  if (s.particles.density > schema::kMaxMagnitude) {
    throw SceneError("particles.density",
                     schema::formatNumber(s.particles.density) + " kg/m^3 (soil.gamma / |gravity| = " +
                         schema::formatNumber(s.soil.gamma) + " / " + schema::formatNumber(s.gravity.norm()) +
                         ") exceeds " + schema::formatNumber(schema::kMaxMagnitude) +
                         "; set particles.density, or a larger |gravity|");
  }
  for (int a = 0; a < 3; ++a) {
    const double extent = s.grid.max[a] - s.grid.min[a];
    const double n = SparseGrid::vertexCount(extent, s.grid.dx);
    const char* axis = a == 0 ? "x" : (a == 1 ? "y" : "z");
    if (extent / s.grid.dx < 1.0 - 1e-9) {
      throw SceneError("grid.dx", schema::formatNumber(s.grid.dx) + " m is larger than the grid's extent along " + axis +
                                      " (grid.max - grid.min = " + schema::formatNumber(extent) + " m)");
    }
    if (n > double(kMaxGridVerticesPerAxis)) {
      throw SceneError("grid.dx", schema::formatNumber(s.grid.dx) + " m gives " + schema::formatNumber(n) +
                                      " vertices along " + axis + "; at most " +
                                      std::to_string(kMaxGridVerticesPerAxis) + " are allowed");
    }
  }
  // A plane (or a dome's plane) above the grid fills its top vertex layer with soil: the free
  // surface lies outside the grid, no slope sample or buried tool's probe finds it, and every
  // cut logged no force at all (a ground 1 cm above grid.max z: 0 N where the ground at grid.max
  // z gave 356 kN). The grid's last vertex reaches grid.max (SparseGrid::vertexCount), so a
  // ground at grid.max z or below is inside it.
  if ((s.terrain.type == TerrainType::Plane || s.terrain.type == TerrainType::Dome) &&
      s.terrain.height > s.grid.max.z()) {
    throw SceneError("terrain.height", schema::formatNumber(s.terrain.height) + " m is above grid.max z (" +
                                           schema::formatNumber(s.grid.max.z()) +
                                           " m): the soil fills the grid's top and its surface lies outside the "
                                           "grid, where no cut can find it; raise grid.max z to the ground or above");
  }
  // A heightmap whose lowest grey level maps above grid.max z lies above the grid everywhere
  // (one partly above is not known before its pixels are read).
  if (s.terrain.type == TerrainType::Heightmap && s.terrain.height_range.minCoeff() > s.grid.max.z()) {
    throw SceneError("terrain.height_range",
                     "[" + schema::formatNumber(s.terrain.height_range.x()) + ", " +
                         schema::formatNumber(s.terrain.height_range.y()) + "] m lies above grid.max z (" +
                         schema::formatNumber(s.grid.max.z()) +
                         " m): the soil fills the grid's top and its surface lies outside the grid, where no "
                         "cut can find it; raise grid.max z to the ground or above");
  }
  double tool_width = 0.0;  // [m]; a mesh tool's width is known only once it is loaded
  if (const PlateShape* plate = s.tool.shape.plate()) tool_width = plate->width;
  if (const BoxShape* box = s.tool.shape.box()) tool_width = box->max.x() - box->min.x();
  if (const BucketShape* bucket = s.tool.shape.bucket()) tool_width = bucket->width;
  if (tool_width > 0.0) checkSliceWidth(s, tool_width, "");
  if (s.render.enabled && double(s.render.width) * s.render.height > double(kMaxFramePixels)) {
    throw SceneError("render.width", std::to_string(s.render.width) + " x render.height " +
                                         std::to_string(s.render.height) + " = " +
                                         schema::formatNumber(double(s.render.width) * s.render.height) +
                                         " pixels; at most " + std::to_string(kMaxFramePixels) + " per frame");
  }
}

// The validated, default-filled document into a Scene: every row that applies stores its
// value through its binding, in table order (so checks across keys see the earlier rows).
Scene fromJson(const json& doc, const std::string& base_dir) {
  Scene s;
  for (const schema::Key& k : schema::keys()) {
    if (!k.set || schema::isElement(k) || !schema::applies(k, doc)) continue;
    if (const json* v = at(doc, k.path)) {
      k.set(s, *v, base_dir);
    } else if (k.derive) {
      k.derive(s);
    }
  }
  checkRepresentable(s);
  return s;
}

}  // namespace

std::int64_t Scene::stepCount() const {
  const double r = duration / dt;
  // duration / dt is a whole number up to round-off in most scenes (4.0 / 0.01); beyond a
  // double (dt 5e-324) it is infinite, and r - 1e-9 r NaN: counted as infinitely many.
  const double n = std::isfinite(r) ? std::ceil(r - 1e-9 * std::max(1.0, r)) : r;
  // Computed in double and compared before the conversion: a ratio of 1e10 (dt 1e-10) must
  // not wrap (it used to run one step through an int overflow).
  if (!(n <= double(kMaxSteps))) {
    throw SceneError("dt", "duration / dt = " + schema::formatNumber(duration) + " s / " + schema::formatNumber(dt) +
                               " s = " + schema::formatNumber(n) + " steps; at most " +
                               std::to_string(kMaxSteps) + " steps are allowed (raise dt or lower duration)");
  }
  return std::max<std::int64_t>(1, static_cast<std::int64_t>(n));
}

Scene loadSceneJson(const nlohmann::json& doc_in, const std::string& base_dir,
                    const std::vector<std::string>& overrides) {
  json doc = doc_in;
  if (doc.is_null()) doc = json::object();
  if (!doc.is_object()) throw SceneError("", "a scene file must hold a JSON object");
  for (const std::string& o : overrides) applyOverride(doc, o);
  schema::validate(doc);
  schema::fillDefaults(doc);
  return fromJson(doc, base_dir);
}

Scene loadScene(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw SceneError("", "scene file " + path + " is a directory, not a file");
  // A scene is a few kB; refuse to read a huge file (a mistaken path) whole, and anything that
  // is not a regular file (/dev/zero read until std::bad_alloc, a FIFO blocked the run).
  constexpr std::uintmax_t kMaxSceneBytes = std::uintmax_t(64) << 20;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > kMaxSceneBytes)
    throw SceneError("", "scene file " + path + " is " + std::to_string(size) + " bytes; the limit is 64 MiB");
  std::string text;
  try {
    text = readRegularFile(path, kMaxSceneBytes, "scene file");
  } catch (const Error& e) {
    throw SceneError("", e.what());
  }
  const fs::path abs = fs::absolute(fs::path(path)).lexically_normal();
  Scene s = loadSceneText(text, path, abs.parent_path().string(), overrides);
  s.source_path = abs.string();
  return s;
}

Scene loadSceneText(const std::string& text, const std::string& path, const std::string& base_dir,
                    const std::vector<std::string>& overrides) {
  checkJsonText(text, path);
  json doc;
  try {
    DuplicateKeyCheck duplicates;
    json::sax_parse(text, &duplicates);
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line L, column C: ...".
    std::string msg = e.what();
    const auto close = msg.find("] ");
    if (close != std::string::npos) msg = msg.substr(close + 2);
    throw SceneError("", path + ": " + msg);
  } catch (const json::exception& e) {  // out_of_range etc.: name the file at least
    throw SceneError("", path + ": " + e.what());
  } catch (const SceneError& e) {  // a duplicate key
    throw SceneError(e.keyPath(), std::string(e.what()).substr(e.keyPath().size() + 2) + " (in " + path + ")");
  }
  // A file holding just `null` is no scene (loadSceneJson takes a null document as the
  // default scene, for callers that build one in code).
  if (doc.is_null()) throw SceneError("", "a scene file must hold a JSON object, got null (in " + path + ")");
  try {
    return loadSceneJson(doc, base_dir, overrides);
  } catch (const SceneError& e) {
    // Name the file too: batches load many scenes.
    const std::string what = e.what();
    const std::string msg = e.keyPath().empty() ? what : what.substr(e.keyPath().size() + 2);
    throw SceneError(e.keyPath(), msg + " (in " + path + ")");
  }
}

nlohmann::json resolvedJson(const Scene& s) {
  json j = json::object();
  for (const schema::Key& k : schema::keys()) {
    if (!k.get || schema::isElement(k) || !schema::applies(k, s)) continue;
    json* node = &j;
    std::stringstream ss(k.path);
    std::string part;
    while (std::getline(ss, part, '.')) node = &(*node)[part];
    *node = k.get(s);
  }
  return j;
}

std::string sceneKeysMarkdown() { return schema::markdown(); }

}  // namespace terracut
