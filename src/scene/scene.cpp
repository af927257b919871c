// Scene loading: parse (duplicate keys rejected), apply --set overrides, validate against the
// key table (scene/schema.h), fill defaults, convert to the structs (degrees -> radians,
// asset paths -> absolute), then the checks that involve several keys. resolvedJson() is the
// inverse, exact: loadSceneJson(resolvedJson(s)) == s bit for bit.
#include "scene/scene.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "scene/json_text_check.h"
#include "scene/schema.h"

namespace terracut {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

double radFromDeg(double d) { return d * kDegToRad; }

// The degree value that radFromDeg maps back to exactly r (there is one for every angle that
// came from a file), so that resolvedJson round-trips bit for bit; among the few candidates
// the one with the shortest decimal form, so that 60 is written as 60.
double degFromRad(double r) {
  const double y = r / kDegToRad;
  double best = y;
  size_t best_len = radFromDeg(y) == r ? schema::formatNumber(y).size() : 1000;
  double up = y, down = y;
  for (int i = 0; i < 8; ++i) {
    up = std::nextafter(up, HUGE_VAL);
    down = std::nextafter(down, -HUGE_VAL);
    for (const double c : {up, down}) {
      if (radFromDeg(c) != r) continue;
      const size_t len = schema::formatNumber(c).size();
      if (len < best_len) {
        best = c;
        best_len = len;
      }
    }
  }
  return best;
}

// Normalise, but keep a vector that is already unit to rounding as it is: normalising twice
// is not idempotent in floating point, and resolvedJson must round-trip exactly.
template <class V>
V stableNormalized(const V& v) {
  const double n2 = v.squaredNorm();
  return std::abs(n2 - 1.0) <= 1e-14 ? v : V(v / std::sqrt(n2));
}

Vec2 vec2(const json& j) { return Vec2(j[0].get<double>(), j[1].get<double>()); }
Vec3 vec3(const json& j) { return Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }
json arr(const Vec2& v) { return json::array({v.x(), v.y()}); }
json arr(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json arr(const Quat& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }

std::string index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

// ---- duplicate keys ----------------------------------------------------------------------

// nlohmann keeps the last of duplicate keys; its parser callback sees every key, so a stack
// of the keys seen per open object catches them (and tracks the path for the message).
class DuplicateKeyCheck {
 public:
  bool operator()(int, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    switch (event) {
      case E::object_start: frames_.push_back({true, {}, {}, 0}); break;
      case E::array_start: frames_.push_back({false, {}, {}, 0}); break;
      case E::key: {
        Frame& f = frames_.back();
        const std::string k = parsed.get<std::string>();
        if (!f.keys.insert(k).second) throw SceneError(path(k), "duplicate key");
        f.key = k;
        break;
      }
      case E::object_end:
      case E::array_end:
        frames_.pop_back();
        elementDone();
        break;
      case E::value: elementDone(); break;
    }
    return true;
  }

 private:
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;   ///< object: the key being parsed
    size_t count;      ///< array: elements completed
  };
  void elementDone() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().count;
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
  if (value.is_discarded() || (string_key && !value.is_string())) value = raw;
  *node = value;
}

// ---- conversion from the validated, default-filled document -------------------------------

Quat rpyToQuat(const Vec3& rpy_deg) {
  const Quat q = Eigen::AngleAxisd(radFromDeg(rpy_deg.z()), Vec3::UnitZ()) *
                 Eigen::AngleAxisd(radFromDeg(rpy_deg.y()), Vec3::UnitY()) *
                 Eigen::AngleAxisd(radFromDeg(rpy_deg.x()), Vec3::UnitX());
  return q.normalized();
}

Quat quatFrom(const json& j, const std::string& path) {
  Quat q(j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>());
  if (!(q.squaredNorm() > 1e-24)) throw SceneError(path, "quaternion has zero length");
  q.coeffs() = stableNormalized(Eigen::Vector4d(q.coeffs()));
  return q;
}

void checkFrame(const Vec3& normal, const Vec3& width_axis, const std::string& path) {
  if (!(normal.norm() > 1e-12)) throw SceneError(path + ".normal", "must not be zero");
  if (!(width_axis.norm() > 1e-12)) throw SceneError(path + ".width_axis", "must not be zero");
  if (!(normal.cross(width_axis).norm() > 1e-6 * normal.norm() * width_axis.norm())) {
    throw SceneError(path + ".width_axis", "is parallel to the normal " + json(arr(normal)).dump());
  }
}

// A pose object; absent keys come from `base` (tool.pose for keyframes).
PoseConfig readPose(const json& j, const PoseConfig& base, const std::string& path) {
  PoseConfig p = base;
  if (j.contains("position")) p.position = vec3(j["position"]);
  if (j.contains("rpy_deg") || j.contains("quat")) {
    const Quat q = j.contains("rpy_deg") ? rpyToQuat(vec3(j["rpy_deg"])) : quatFrom(j["quat"], path + ".quat");
    p.normal = q * Vec3::UnitZ();
    p.width_axis = q * Vec3::UnitX();
  } else {
    if (j.contains("normal")) p.normal = vec3(j["normal"]);
    if (j.contains("width_axis")) p.width_axis = vec3(j["width_axis"]);
  }
  checkFrame(p.normal, p.width_axis, path);
  return p;
}

std::string resolveAsset(const std::string& given, const std::string& base_dir,
                         const std::string& key) {
  fs::path p(given);
  if (p.is_relative()) p = fs::path(base_dir.empty() ? "." : base_dir) / p;
  p = fs::absolute(p).lexically_normal();
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) {
    throw SceneError(key, "file not found: " + p.string() + " (given \"" + given +
                              "\", relative to the scene file's directory)");
  }
  return p.string();
}

VolumeEstimator volumeFrom(const std::string& s) {
  return s == "paper" ? VolumeEstimator::Paper : VolumeEstimator::Centered;
}

void readMotion(const json& j, Scene& s) {
  MotionConfig& m = s.tool.motion;
  m.type = j["type"].get<std::string>();
  const std::string base = "tool.motion";
  if (m.type == "linear") {
    m.velocity = vec3(j["velocity"]);
    m.angular_velocity = vec3(j["angular_velocity"]);
  } else if (m.type == "keyframes") {
    const json& ks = j["keyframes"];
    for (size_t i = 0; i < ks.size(); ++i) {
      const std::string kp = index(base + ".keyframes", i);
      Keyframe k;
      k.t = ks[i]["t"].get<double>();
      if (i > 0 && !(k.t > m.keyframes.back().t)) {
        throw SceneError(kp + ".t", schema::formatNumber(k.t) + " is not after the previous keyframe's t (" +
                                        schema::formatNumber(m.keyframes.back().t) + ")");
      }
      const json pose = ks[i].value("pose", json::object());
      const PoseConfig pc = readPose(pose, s.tool.pose, kp + ".pose");
      k.pose.position = pc.position;
      // A quaternion is kept as given (normalised) so that resolvedJson, which writes
      // keyframe orientations as quat, reproduces it exactly.
      k.pose.rotation = pose.contains("quat") ? quatFrom(pose["quat"], kp + ".pose.quat") : pc.pose().rotation;
      m.keyframes.push_back(k);
    }
  } else if (m.type == "joints") {
    const json& js = j["joints"];
    for (size_t i = 0; i < js.size(); ++i) {
      const std::string jp = index(base + ".joints", i);
      JointConfig jc;
      jc.pivot = vec3(js[i]["pivot"]);
      const Vec3 axis = vec3(js[i]["axis"]);
      if (!(axis.norm() > 1e-12)) throw SceneError(jp + ".axis", "must not be zero");
      jc.axis = stableNormalized(axis);
      const json& rs = js[i]["rates"];
      for (size_t r = 0; r < rs.size(); ++r) {
        const double t = rs[r]["t"].get<double>();
        if (r > 0 && !(t > jc.schedule_t.back())) {
          throw SceneError(index(jp + ".rates", r) + ".t",
                           schema::formatNumber(t) + " is not after the previous entry's t (" +
                               schema::formatNumber(jc.schedule_t.back()) + ")");
        }
        jc.schedule_t.push_back(t);
        jc.schedule_rate.push_back(radFromDeg(rs[r]["rate_deg_s"].get<double>()));
      }
      m.joints.push_back(jc);
    }
  } else {  // dynamic
    m.mass = j["mass"].get<double>();
    m.drive_force = vec3(j["drive_force"]);
    m.drive_torque = vec3(j["drive_torque"]);
    m.hold_weight = j["hold_weight"].get<bool>();
    m.lock_rotation = j["lock_rotation"].get<bool>();
  }
}

// Checks across keys that keep every derived quantity representable (docs/scene_keys.md,
// "Limits"): the step count, vertices per grid axis, slices across the tool, frame size.
void checkRepresentable(const Scene& s) {
  (void)s.stepCount();  // throws above kMaxSteps
  for (int a = 0; a < 3; ++a) {
    const double extent = s.grid.max[a] - s.grid.min[a];
    const double n = std::floor(extent / s.grid.dx + 1e-9) + 1.0;
    const char* axis = a == 0 ? "x" : (a == 1 ? "y" : "z");
    if (n < 2.0) {
      throw SceneError("grid.dx", schema::formatNumber(s.grid.dx) + " m is larger than the grid's extent along " + axis +
                                      " (grid.max - grid.min = " + schema::formatNumber(extent) + " m)");
    }
    if (n > double(kMaxGridVerticesPerAxis)) {
      throw SceneError("grid.dx", schema::formatNumber(s.grid.dx) + " m gives " + schema::formatNumber(n) +
                                      " vertices along " + axis + "; at most " +
                                      std::to_string(kMaxGridVerticesPerAxis) + " are allowed");
    }
  }
  double tool_width = 0.0;  // [m]; a mesh tool's width is known only once it is loaded
  if (s.tool.shape.type == "plate") tool_width = s.tool.shape.width;
  if (s.tool.shape.type == "box") tool_width = s.tool.shape.box_max.x() - s.tool.shape.box_min.x();
  if (tool_width / s.cutting.slice_width > double(kMaxSlices)) {
    throw SceneError("cutting.slice_width", schema::formatNumber(s.cutting.slice_width) + " m cuts the " +
                                                schema::formatNumber(tool_width) + " m wide tool into more than " +
                                                std::to_string(kMaxSlices) + " slices");
  }
  if (s.render.enabled && double(s.render.width) * s.render.height > double(kMaxFramePixels)) {
    throw SceneError("render.width", std::to_string(s.render.width) + " x render.height " +
                                         std::to_string(s.render.height) + " = " +
                                         schema::formatNumber(double(s.render.width) * s.render.height) +
                                         " pixels; at most " + std::to_string(kMaxFramePixels) + " per frame");
  }
}

Scene fromJson(const json& j, const std::string& base_dir) {
  Scene s;
  s.name = j["name"].get<std::string>();
  s.description = j["description"].get<std::string>();
  s.dt = j["dt"].get<double>();
  s.duration = j["duration"].get<double>();
  s.gravity = vec3(j["gravity"]);
  if (!(s.gravity.norm() > 0.0)) throw SceneError("gravity", "must not be zero");

  const json& g = j["grid"];
  s.grid.dx = g["dx"].get<double>();
  s.grid.min = vec3(g["min"]);
  s.grid.max = vec3(g["max"]);
  s.grid.volume = volumeFrom(g["volume"].get<std::string>());
  for (int a = 0; a < 3; ++a) {
    if (!(s.grid.max[a] > s.grid.min[a])) {
      throw SceneError("grid.max", "component " + std::to_string(a) + " (" +
                                       schema::formatNumber(s.grid.max[a]) +
                                       ") must exceed grid.min's (" +
                                       schema::formatNumber(s.grid.min[a]) + ")");
    }
  }

  const json& te = j["terrain"];
  TerrainConfig& t = s.terrain;
  t.type = te["type"].get<std::string>();
  if (t.type == "plane" || t.type == "dome") t.height = te["height"].get<double>();
  if (t.type == "dome") {
    t.center = vec2(te["center"]);
    t.radius = te["radius"].get<double>();
    t.dome_height = te["dome_height"].get<double>();
  }
  if (t.type == "heightmap" || t.type == "mesh") {
    t.path = resolveAsset(te["path"].get<std::string>(), base_dir, "terrain.path");
  }
  if (t.type == "heightmap") {
    t.size = vec2(te["size"]);
    t.height_range = vec2(te["height_range"]);
  }

  const json& so = j["soil"];
  s.soil.gamma = so["gamma"].get<double>();
  s.soil.phi = radFromDeg(so["phi_deg"].get<double>());
  s.soil.c = so["c"].get<double>();
  s.soil.delta = radFromDeg(so["delta_deg"].get<double>());
  s.soil.ca = so["ca"].get<double>();
  s.soil.c1 = so["c1"].get<double>();
  s.soil.k_sing = so["k_sing"].get<double>();
  s.soil.nominal_depth = so["nominal_depth"].get<double>();

  const json& sh = j["tool"]["shape"];
  ToolShapeConfig& shape = s.tool.shape;
  shape.type = sh["type"].get<std::string>();
  if (shape.type == "plate") {
    shape.width = sh["width"].get<double>();
    shape.length = sh["length"].get<double>();
    shape.thickness = sh["thickness"].get<double>();
  } else if (shape.type == "box") {
    shape.box_min = vec3(sh["min"]);
    shape.box_max = vec3(sh["max"]);
    for (int a = 0; a < 3; ++a) {
      if (!(shape.box_max[a] > shape.box_min[a])) {
        throw SceneError("tool.shape.max", "component " + std::to_string(a) +
                                               " must exceed tool.shape.min's");
      }
    }
  } else {
    shape.path = resolveAsset(sh["path"].get<std::string>(), base_dir, "tool.shape.path");
  }
  s.tool.pose = readPose(j["tool"]["pose"], PoseConfig{}, "tool.pose");
  readMotion(j["tool"]["motion"], s);

  const json& cu = j["cutting"];
  s.cutting.enabled = cu["enabled"].get<bool>();
  s.cutting.slice_width = cu["slice_width"].get<double>();
  s.cutting.slope_decay = cu["slope_decay"].get<double>();
  s.cutting.slope_march = cu["slope_march"].get<double>();
  s.cutting.log_slices = cu["log_slices"].get<bool>();

  const json& pa = j["particles"];
  s.particles.enabled = pa["enabled"].get<bool>();
  s.particles.radius = pa["radius"].get<double>();
  s.particles.density = pa["density"].get<double>();
  s.particles.max_count = static_cast<int>(pa["max_count"].get<double>());
  s.particles.friction = pa["friction"].get<double>();
  s.particles.rest_speed = pa["rest_speed"].get<double>();
  s.particles.rest_time = pa["rest_time"].get<double>();
  s.particles.rolling_friction = pa["rolling_friction"].get<double>();
  s.particles.spawn_gap = pa["spawn_gap"].get<double>();
  s.particles.spawn_layers = static_cast<int>(pa["spawn_layers"].get<double>());
  s.particles.solver_iterations = static_cast<int>(pa["solver_iterations"].get<double>());
  s.particles.substeps = static_cast<int>(pa["substeps"].get<double>());

  const json& re = j["render"];
  RenderConfig& r = s.render;
  r.enabled = re["enabled"].get<bool>();
  r.width = static_cast<int>(re["width"].get<double>());
  r.height = static_cast<int>(re["height"].get<double>());
  r.every = static_cast<int>(re["every"].get<double>());
  r.slope_lines = re["slope_lines"].get<bool>();
  r.ground_grid = re["ground_grid"].get<bool>();
  const json& ca = re["camera"];
  r.camera.eye = vec3(ca["eye"]);
  r.camera.target = vec3(ca["target"]);
  r.camera.up = vec3(ca["up"]);
  r.camera.fov_deg = ca["fov_deg"].get<double>();
  const Vec3 view = r.camera.target - r.camera.eye;
  if (!(view.norm() > 1e-9)) throw SceneError("render.camera.target", "must differ from render.camera.eye");
  if (!(view.cross(r.camera.up).norm() > 1e-6 * view.norm() * r.camera.up.norm())) {
    throw SceneError("render.camera.up", "is zero or parallel to the viewing direction");
  }
  checkRepresentable(s);
  return s;
}

}  // namespace

Pose PoseConfig::pose() const {
  Pose p;
  p.position = position;
  p.rotation = toolFrame(normal, width_axis);
  return p;
}

std::int64_t Scene::stepCount() const {
  const double r = duration / dt;
  // duration / dt is a whole number up to round-off in most scenes (4.0 / 0.01).
  const double n = std::ceil(r - 1e-9 * std::max(1.0, r));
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
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError("", "cannot open scene file " + path);
  // A scene is a few kB; refuse to read a huge file (a device, a mistaken path) whole.
  constexpr std::uintmax_t kMaxSceneBytes = std::uintmax_t(64) << 20;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > kMaxSceneBytes)
    throw SceneError("", "scene file " + path + " is " + std::to_string(size) + " bytes; the limit is 64 MiB");
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  if (text.size() > kMaxSceneBytes) throw SceneError("", "scene file " + path + " is larger than 64 MiB");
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
    doc = json::parse(text, DuplicateKeyCheck());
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
  json j;
  j["name"] = s.name;
  j["description"] = s.description;
  j["dt"] = s.dt;
  j["duration"] = s.duration;
  j["gravity"] = arr(s.gravity);
  j["grid"] = {{"dx", s.grid.dx},
               {"min", arr(s.grid.min)},
               {"max", arr(s.grid.max)},
               {"volume", s.grid.volume == VolumeEstimator::Paper ? "paper" : "centered"}};

  const TerrainConfig& t = s.terrain;
  json te = {{"type", t.type}};
  if (t.type == "plane" || t.type == "dome") te["height"] = t.height;
  if (t.type == "dome") {
    te["center"] = arr(t.center);
    te["radius"] = t.radius;
    te["dome_height"] = t.dome_height;
  }
  if (t.type == "heightmap" || t.type == "mesh") te["path"] = t.path;
  if (t.type == "heightmap") {
    te["size"] = arr(t.size);
    te["height_range"] = arr(t.height_range);
  }
  j["terrain"] = te;

  j["soil"] = {{"gamma", s.soil.gamma},
               {"phi_deg", degFromRad(s.soil.phi)},
               {"c", s.soil.c},
               {"delta_deg", degFromRad(s.soil.delta)},
               {"ca", s.soil.ca},
               {"c1", s.soil.c1},
               {"k_sing", s.soil.k_sing},
               {"nominal_depth", s.soil.nominal_depth}};

  const ToolShapeConfig& sh = s.tool.shape;
  json shape = {{"type", sh.type}};
  if (sh.type == "plate") {
    shape["width"] = sh.width;
    shape["length"] = sh.length;
    shape["thickness"] = sh.thickness;
  } else if (sh.type == "box") {
    shape["min"] = arr(sh.box_min);
    shape["max"] = arr(sh.box_max);
  } else {
    shape["path"] = sh.path;
  }
  const PoseConfig& p = s.tool.pose;
  json pose = {{"position", arr(p.position)}, {"normal", arr(p.normal)}, {"width_axis", arr(p.width_axis)}};

  const MotionConfig& m = s.tool.motion;
  json motion = {{"type", m.type}};
  if (m.type == "linear") {
    motion["velocity"] = arr(m.velocity);
    motion["angular_velocity"] = arr(m.angular_velocity);
  } else if (m.type == "keyframes") {
    json ks = json::array();
    for (const Keyframe& k : m.keyframes) {
      ks.push_back({{"t", k.t}, {"pose", {{"position", arr(k.pose.position)}, {"quat", arr(k.pose.rotation)}}}});
    }
    motion["keyframes"] = ks;
  } else if (m.type == "joints") {
    json js = json::array();
    for (const JointConfig& jc : m.joints) {
      json rates = json::array();
      for (size_t i = 0; i < jc.schedule_t.size(); ++i) {
        rates.push_back({{"t", jc.schedule_t[i]}, {"rate_deg_s", degFromRad(jc.schedule_rate[i])}});
      }
      js.push_back({{"pivot", arr(jc.pivot)}, {"axis", arr(jc.axis)}, {"rates", rates}});
    }
    motion["joints"] = js;
  } else {
    motion["mass"] = m.mass;
    motion["drive_force"] = arr(m.drive_force);
    motion["drive_torque"] = arr(m.drive_torque);
    motion["hold_weight"] = m.hold_weight;
    motion["lock_rotation"] = m.lock_rotation;
  }
  j["tool"] = {{"shape", shape}, {"pose", pose}, {"motion", motion}};

  const CuttingConfig& c = s.cutting;
  j["cutting"] = {{"enabled", c.enabled},
                  {"slice_width", c.slice_width},
                  {"slope_decay", c.slope_decay},
                  {"slope_march", c.slope_march},
                  {"log_slices", c.log_slices}};
  const ParticleConfig& pa = s.particles;
  j["particles"] = {{"enabled", pa.enabled},   {"radius", pa.radius},
                    {"density", pa.density},   {"max_count", pa.max_count},
                    {"friction", pa.friction}, {"rest_speed", pa.rest_speed},
                    {"rest_time", pa.rest_time}, {"rolling_friction", pa.rolling_friction},
                    {"spawn_gap", pa.spawn_gap}, {"spawn_layers", pa.spawn_layers},
                    {"solver_iterations", pa.solver_iterations}, {"substeps", pa.substeps}};
  const RenderConfig& r = s.render;
  j["render"] = {{"enabled", r.enabled},
                 {"width", r.width},
                 {"height", r.height},
                 {"every", r.every},
                 {"slope_lines", r.slope_lines},
                 {"ground_grid", r.ground_grid},
                 {"camera", {{"eye", arr(r.camera.eye)},
                             {"target", arr(r.camera.target)},
                             {"up", arr(r.camera.up)},
                             {"fov_deg", r.camera.fov_deg}}}};
  return j;
}

std::string sceneKeysMarkdown() { return schema::markdown(); }

}  // namespace terracut
