// Scene loading (docs/model.md sections 1, 4, 10): the example scene of docs/model.md section 10 loads as written, every kind of bad
// input is rejected with its key path, --set overrides, and resolvedJson round-trips exactly.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "core/error.h"
#include "scene/scene.h"
#include "scene/schema.h"

using namespace terracut;
using nlohmann::json;

namespace {

const std::string kScenes = std::string(TERRACUT_TEST_DATA) + "/scenes";
constexpr double kPi = 3.14159265358979323846;

// Bitwise equality of every field the loader sets (source_path aside).
void requireSameScene(const Scene& a, const Scene& b) {
  auto v = [](const auto& x, const auto& y) { return (x.array() == y.array()).all(); };
  CHECK(a.name == b.name);
  CHECK(a.description == b.description);
  CHECK(a.dt == b.dt);
  CHECK(a.duration == b.duration);
  CHECK(v(a.gravity, b.gravity));
  CHECK(a.grid.dx == b.grid.dx);
  CHECK(v(a.grid.min, b.grid.min));
  CHECK(v(a.grid.max, b.grid.max));
  CHECK(a.grid.volume == b.grid.volume);
  const TerrainConfig &ta = a.terrain, &tb = b.terrain;
  CHECK(ta.type == tb.type);
  CHECK(ta.height == tb.height);
  CHECK(v(ta.center, tb.center));
  CHECK(ta.radius == tb.radius);
  CHECK(ta.dome_height == tb.dome_height);
  CHECK(ta.path == tb.path);
  CHECK(v(ta.size, tb.size));
  CHECK(v(ta.height_range, tb.height_range));
  CHECK(a.soil.gamma == b.soil.gamma);
  CHECK(a.soil.phi == b.soil.phi);
  CHECK(a.soil.c == b.soil.c);
  CHECK(a.soil.delta == b.soil.delta);
  CHECK(a.soil.ca == b.soil.ca);
  CHECK(a.soil.c1 == b.soil.c1);
  CHECK(a.soil.k_sing == b.soil.k_sing);
  CHECK(a.soil.nominal_depth == b.soil.nominal_depth);
  const ToolShapeConfig &sa = a.tool.shape, &sb = b.tool.shape;
  REQUIRE(sa.type() == sb.type());
  if (sa.plate()) {
    CHECK(sa.plate()->width == sb.plate()->width);
    CHECK(sa.plate()->length == sb.plate()->length);
    CHECK(sa.plate()->thickness == sb.plate()->thickness);
  }
  if (sa.box()) {
    CHECK(v(sa.box()->min, sb.box()->min));
    CHECK(v(sa.box()->max, sb.box()->max));
  }
  if (sa.mesh()) CHECK(sa.mesh()->path == sb.mesh()->path);
  CHECK(v(a.tool.pose.position, b.tool.pose.position));
  CHECK(v(a.tool.pose.normal, b.tool.pose.normal));
  CHECK(v(a.tool.pose.width_axis, b.tool.pose.width_axis));
  const MotionConfig &ma = a.tool.motion, &mb = b.tool.motion;
  CHECK(ma.type == mb.type);
  CHECK(v(ma.velocity, mb.velocity));
  CHECK(v(ma.angular_velocity, mb.angular_velocity));
  REQUIRE(ma.keyframes.size() == mb.keyframes.size());
  for (size_t i = 0; i < ma.keyframes.size(); ++i) {
    CAPTURE(i);
    CHECK(ma.keyframes[i].t == mb.keyframes[i].t);
    CHECK(v(ma.keyframes[i].pose.position, mb.keyframes[i].pose.position));
    CHECK(v(ma.keyframes[i].pose.rotation.coeffs(), mb.keyframes[i].pose.rotation.coeffs()));
  }
  REQUIRE(ma.joints.size() == mb.joints.size());
  for (size_t i = 0; i < ma.joints.size(); ++i) {
    CAPTURE(i);
    CHECK(v(ma.joints[i].pivot, mb.joints[i].pivot));
    CHECK(v(ma.joints[i].axis, mb.joints[i].axis));
    CHECK(ma.joints[i].schedule_t == mb.joints[i].schedule_t);
    CHECK(ma.joints[i].schedule_rate == mb.joints[i].schedule_rate);
  }
  CHECK(ma.mass == mb.mass);
  CHECK(v(ma.drive_force, mb.drive_force));
  CHECK(v(ma.drive_torque, mb.drive_torque));
  CHECK(ma.hold_weight == mb.hold_weight);
  CHECK(ma.lock_rotation == mb.lock_rotation);
  CHECK(a.cutting.enabled == b.cutting.enabled);
  CHECK(a.cutting.slice_width == b.cutting.slice_width);
  CHECK(a.cutting.slope_decay == b.cutting.slope_decay);
  CHECK(a.cutting.slope_march == b.cutting.slope_march);
  CHECK(a.cutting.log_slices == b.cutting.log_slices);
  const ParticleConfig &pa = a.particles, &pb = b.particles;
  CHECK(pa.enabled == pb.enabled);
  CHECK(pa.radius == pb.radius);
  CHECK(pa.density == pb.density);
  CHECK(pa.max_count == pb.max_count);
  CHECK(pa.friction == pb.friction);
  CHECK(pa.rest_speed == pb.rest_speed);
  CHECK(pa.rest_time == pb.rest_time);
  CHECK(pa.rolling_friction == pb.rolling_friction);
  CHECK(pa.spawn_gap == pb.spawn_gap);
  CHECK(pa.spawn_layers == pb.spawn_layers);
  CHECK(pa.solver_iterations == pb.solver_iterations);
  CHECK(pa.substeps == pb.substeps);
  const RenderConfig &ra = a.render, &rb = b.render;
  CHECK(ra.enabled == rb.enabled);
  CHECK(ra.width == rb.width);
  CHECK(ra.height == rb.height);
  CHECK(ra.every == rb.every);
  CHECK(ra.slope_lines == rb.slope_lines);
  CHECK(ra.ground_grid == rb.ground_grid);
  CHECK(v(ra.camera.eye, rb.camera.eye));
  CHECK(v(ra.camera.target, rb.camera.target));
  CHECK(v(ra.camera.up, rb.camera.up));
  CHECK(ra.camera.fov_deg == rb.camera.fov_deg);
}

// The SceneError of loading `doc` with `overrides`; fails the test when it loads.
SceneError errorOf(const json& doc, const std::vector<std::string>& overrides = {}) {
  try {
    loadSceneJson(doc, kScenes, overrides);
  } catch (const SceneError& e) {
    return e;
  }
  FAIL("expected a SceneError for " << doc.dump());
  return SceneError("", "");
}

void checkError(const json& doc, const std::string& key_path, const std::string& fragment,
                const std::vector<std::string>& overrides = {}) {
  const SceneError e = errorOf(doc, overrides);
  const std::string message = e.what();
  CAPTURE(message);
  CHECK(e.keyPath() == key_path);
  CHECK(message.find(fragment) != std::string::npos);
}

// One scene per terrain / shape / motion type, with non-default values everywhere.
std::vector<json> variants() {
  std::vector<json> v;
  v.push_back(json::object());
  v.push_back(json::parse(R"({
    "name": "dome_box_keyframes", "description": "every key", "dt": 0.02, "duration": 3.3,
    "gravity": [0.1, 0, -9.7],
    "grid": {"dx": 0.1, "min": [-1, -2, -3], "max": [4, 5, 6], "volume": "paper"},
    "terrain": {"type": "dome", "height": -0.25, "center": [2.5, 0.5], "radius": 1.7, "dome_height": 0.9},
    "soil": {"gamma": 16000, "phi_deg": 33.3, "c": 1200, "delta_deg": 17.7, "ca": 300, "c1": 50,
             "k_sing": 2e6, "nominal_depth": 0.7},
    "tool": {"shape": {"type": "box", "min": [-1, 0, -0.1], "max": [1, 1.5, 0]},
             "pose": {"position": [0.5, 0.25, -0.3], "normal": [1, 0, 1], "width_axis": [0, 1, 0.1]},
             "motion": {"type": "keyframes", "keyframes": [
               {"t": 0},
               {"t": 1.5, "pose": {"position": [2, 0, -0.4], "rpy_deg": [10, -50, 5]}},
               {"t": 2.25, "pose": {"quat": [0.9, 0.1, -0.3, 0.2]}},
               {"t": 3, "pose": {"normal": [0.7, 0.1, 0.7]}}]}},
    "cutting": {"enabled": false, "slice_width": 0.05, "slope_decay": 0.3, "slope_march": 2, "log_slices": true},
    "particles": {"enabled": true, "radius": 0.07, "density": 1700, "max_count": 123, "friction": 0.4,
                  "rest_speed": 0.02, "rest_time": 0.7},
    "render": {"enabled": true, "width": 640, "height": 480, "every": 2, "slope_lines": false,
               "ground_grid": false,
               "camera": {"eye": [1, 2, 3], "target": [0, 0, 0], "up": [0, 0.1, 1], "fov_deg": 30.5}}
  })"));
  v.push_back(json::parse(R"({
    "terrain": {"type": "heightmap", "path": "assets/bump.pgm", "size": [3, 2], "height_range": [0.25, -0.5]},
    "tool": {"shape": {"type": "mesh", "path": "assets/wedge.obj"},
             "motion": {"type": "joints", "joints": [
               {"pivot": [0, 0, 3], "axis": [1, 2, 3],
                "rates": [{"t": 0, "rate_deg_s": -6.1}, {"t": 3.5, "rate_deg_s": 0}]},
               {"pivot": [4.5, 0, 1.5], "rates": [{"t": 0.5, "rate_deg_s": 15.3}]}]}}
  })"));
  v.push_back(json::parse(R"({
    "terrain": {"type": "mesh", "path": "assets/wedge.obj"},
    "tool": {"pose": {"quat": [1, 0.2, 0, 0]},
             "motion": {"type": "dynamic", "mass": 1500, "drive_force": [2e4, 0, -100]}}
  })"));
  v.push_back(json::parse(R"({
    "tool": {"motion": {"type": "linear", "velocity": [0.5, 0.1, 0], "angular_velocity": [0, 0.2, 0]}}
  })"));
  // A bucket with its defaults but for the height (tool.shape.width, length and thickness
  // then resolve to their table defaults, as for the plate).
  v.push_back(json::parse(R"({"tool": {"shape": {"type": "bucket", "height": 0.6}}})"));
  return v;
}

json at(const json& doc, const std::string& dotted) {
  const json* node = &doc;
  size_t start = 0;
  while (start <= dotted.size()) {
    const size_t dot = dotted.find('.', start);
    const std::string part = dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!node->contains(part)) return json();
    node = &(*node)[part];
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return *node;
}

}  // namespace

TEST_CASE("the docs/model.md section 10 example loads with every key as written") {
  const Scene s = loadScene(kScenes + "/flat_cut.json");
  CHECK(s.name == "flat_cut");
  CHECK(s.dt == 0.01);
  CHECK(s.duration == 4.0);
  CHECK(s.stepCount() == 400);
  CHECK(s.gravity == Vec3(0, 0, -9.81));
  CHECK(s.grid.dx == 0.05);
  CHECK(s.grid.min == Vec3(-2, -4, -2));
  CHECK(s.grid.max == Vec3(8, 4, 1));
  CHECK(s.grid.volume == VolumeEstimator::Centered);
  CHECK(s.terrain.type == TerrainType::Plane);
  CHECK(s.terrain.height == 0.0);
  CHECK(s.soil.gamma == 17658.0);
  CHECK(s.soil.phi == doctest::Approx(35.0 * kPi / 180.0).scale(0).epsilon(1e-15));
  CHECK(s.soil.delta == doctest::Approx(20.0 * kPi / 180.0).scale(0).epsilon(1e-15));
  CHECK(s.soil.c == 0.0);
  CHECK(s.soil.ca == 0.0);
  CHECK(s.soil.c1 == 100.0);
  CHECK(s.soil.k_sing == 1e6);
  CHECK(s.soil.nominal_depth == 1.0);
  REQUIRE(s.tool.shape.type() == ToolShapeType::Plate);
  CHECK(s.tool.shape.plate()->width == 5.0);
  CHECK(s.tool.shape.plate()->length == 2.5);
  CHECK(s.tool.shape.plate()->thickness == 0.05);
  CHECK(s.tool.pose.position == Vec3(0, 0, -0.5));
  CHECK(s.tool.pose.normal == Vec3(0.866, 0, 0.5));
  CHECK(s.tool.pose.width_axis == Vec3(0, 1, 0));
  CHECK(s.tool.motion.type == MotionType::Linear);
  CHECK(s.tool.motion.velocity == Vec3(1, 0, 0));
  CHECK(s.tool.motion.angular_velocity == Vec3::Zero());
  CHECK(s.cutting.slice_width == 0.1);
  CHECK(!s.particles.enabled);
  CHECK(!s.render.enabled);
  CHECK(s.source_path.find("flat_cut.json") != std::string::npos);
  // docs/model.md section 10: the blade leans back towards -x, rho = 60 deg against flat ground.
  const Pose p = s.tool.pose.pose();
  const Vec3 up_tool = p.dirToWorld(Vec3::UnitY());
  CHECK(up_tool.x() < 0);
  CHECK(std::acos(up_tool.normalized().dot(Vec3(-1, 0, 0))) * 180 / kPi == doctest::Approx(60.0).scale(0).epsilon(1e-4));
}

TEST_CASE("an empty scene gets the documented defaults, equal to the struct initialisers") {
  // Exactly: the table's defaults are read from Scene{} (one default per key), and the
  // degree keys convert 35 deg to SoilParams{}.phi bit for bit.
  requireSameScene(loadSceneJson(json::object(), ""), Scene{});
  CHECK(resolvedJson(loadSceneJson(json::object(), "")) == resolvedJson(Scene{}));
}

TEST_CASE("every table default is what the loader produces") {
  int checked = 0;
  for (const json& doc : variants()) {
    const json resolved = resolvedJson(loadSceneJson(doc, kScenes));
    for (const schema::Key& k : schema::keys()) {
      if (k.default_value.is_null() || k.path.find("[]") != std::string::npos) continue;
      if (!at(doc, k.path).is_null()) continue;  // the variant sets it
      const json pose = at(doc, "tool.pose");
      if (k.parent() == "tool.pose" && (pose.contains("quat") || pose.contains("rpy_deg"))) continue;
      const json r = at(resolved, k.path);
      if (r.is_null()) continue;                 // not valid for this variant's types
      CAPTURE(k.path);
      CHECK(r == k.default_value);
      ++checked;
    }
  }
  CHECK(checked > 60);
}

TEST_CASE("every table key appears in the resolved scene of some variant") {
  std::vector<json> resolved;
  for (const json& doc : variants()) resolved.push_back(resolvedJson(loadSceneJson(doc, kScenes)));
  for (const schema::Key& k : schema::keys()) {
    // Pose alternatives resolve to normal/width_axis (tool.pose) or quat (keyframes).
    if (k.name() == "rpy_deg" || (k.name() == "quat" && k.path == "tool.pose.quat")) continue;
    if (k.path.find("[]") != std::string::npos) continue;  // element keys: checked by round trips
    bool found = false;
    for (const json& r : resolved) found = found || !at(r, k.path).is_null();
    CAPTURE(k.path);
    CHECK(found);
  }
}

TEST_CASE("resolvedJson round-trips exactly, also through text") {
  int i = 0;
  for (const json& doc : variants()) {
    CAPTURE(i++);
    const Scene a = loadSceneJson(doc, kScenes);
    const json r = resolvedJson(a);
    requireSameScene(a, loadSceneJson(r, "/somewhere/else"));
    requireSameScene(a, loadSceneJson(json::parse(r.dump(2)), ""));
    CHECK(resolvedJson(loadSceneJson(r, "")) == r);
  }
  const Scene ex = loadScene(kScenes + "/excavator_joints.json");
  requireSameScene(ex, loadSceneJson(json::parse(resolvedJson(ex).dump()), ""));
}

TEST_CASE("degrees in the file are radians in the structs") {
  const Scene s = loadSceneJson(variants()[1], kScenes);
  CHECK(s.soil.phi == 33.3 * (kPi / 180.0));
  CHECK(s.soil.delta == 17.7 * (kPi / 180.0));
  const json r = resolvedJson(s);
  CHECK(r["soil"]["phi_deg"].get<double>() == 33.3);
  CHECK(r["soil"]["delta_deg"].get<double>() == 17.7);
  CHECK(s.render.camera.fov_deg == 30.5);  // RenderConfig keeps the field of view in degrees
  const Scene j = loadSceneJson(variants()[2], kScenes);
  CHECK(j.tool.motion.joints[0].schedule_rate[0] == -6.1 * (kPi / 180.0));
  CHECK(j.tool.motion.joints[1].schedule_rate[0] == 15.3 * (kPi / 180.0));
  CHECK(j.tool.motion.joints[0].axis.norm() == doctest::Approx(1.0).scale(0).epsilon(1e-15));
  CHECK(j.tool.motion.joints[1].axis == Vec3(0, 1, 0));
}

TEST_CASE("pose alternatives rpy_deg and quat give the same frame as normal/width_axis") {
  // rpy [0, -60, 0] is Ry(a), a = -60 deg: local z -> (sin a, 0, cos a), x -> (cos a, 0, -sin a).
  const Scene s = loadScene(kScenes + "/excavator_joints.json");
  const double a = -60.0 * kPi / 180.0;
  CHECK((s.tool.pose.normal - Vec3(std::sin(a), 0, std::cos(a))).norm() < 1e-15);
  CHECK((s.tool.pose.width_axis - Vec3(std::cos(a), 0, -std::sin(a))).norm() < 1e-15);
  const json q = json::parse(R"({"tool": {"pose": {"quat": [0, 0, 0, 2]}}})");  // 180 deg about z
  const Scene sq = loadSceneJson(q, "");
  CHECK((sq.tool.pose.normal - Vec3(0, 0, 1)).norm() < 1e-15);
  CHECK((sq.tool.pose.width_axis - Vec3(-1, 0, 0)).norm() < 1e-15);
  // rpy [90, 0, 0]: roll about x takes the normal (z) to -y.
  const Scene sr = loadSceneJson(json::parse(R"({"tool": {"pose": {"rpy_deg": [90, 0, 0]}}})"), "");
  CHECK((sr.tool.pose.normal - Vec3(0, -1, 0)).norm() < 1e-15);
  CHECK((sr.tool.pose.width_axis - Vec3(1, 0, 0)).norm() < 1e-15);
}

TEST_CASE("unknown keys are rejected with the full key path and a suggestion") {
  checkError(json::parse(R"({"tool": {"shape": {"widht": 3}}})"), "tool.shape.widht",
             "unknown key (did you mean 'width'?)");
  checkError(json::parse(R"({"soil": {"phi": 30}})"), "soil.phi", "did you mean 'phi_deg'?");
  checkError(json::parse(R"({"sol": {}})"), "sol", "did you mean 'soil'?");
  checkError(json::parse(R"({"zzzzzzzzzz": 1})"), "zzzzzzzzzz", "valid here: name, description");
  // An empty name: said so (at the top level the message had no key path to show).
  checkError(json::parse(R"({"": 1})"), "", "unknown key \"\" (an empty name) (valid here: name, description");
  checkError(json::parse(R"({"soil": {"": 1}})"), "soil.", "unknown key \"\" (an empty name)");
  checkError(json::parse(R"({"tool": {"motion": {"type": "joints", "joints": [
               {"pivot": [0, 0, 1], "rates": [{"t": 0, "rate_deg_s": 1}]},
               {"pivot": [0, 0, 1], "rates": [{"t": 0, "rate": 1}]}]}}})"),
             "tool.motion.joints[1].rates[0].rate", "did you mean 'rate_deg_s'?");
}

TEST_CASE("wrong JSON types are rejected") {
  checkError(json::parse(R"({"grid": {"dx": "abc"}})"), "grid.dx", "expected a number, got \"abc\"");
  checkError(json::parse(R"({"grid": {"min": [1, 2]}})"), "grid.min", "expected an array of 3 numbers, got [1,2]");
  checkError(json::parse(R"({"grid": {"min": [1, 2, "x"]}})"), "grid.min", "expected an array of 3 numbers");
  checkError(json::parse(R"({"grid": 3})"), "grid", "expected an object, got 3");
  checkError(json::parse(R"({"particles": {"enabled": 1}})"), "particles.enabled", "expected true or false");
  checkError(json::parse(R"({"particles": {"max_count": 10.5}})"), "particles.max_count", "expected an integer");
  checkError(json::parse(R"({"name": 5})"), "name", "expected a string");
  checkError(json::parse(R"({"grid": {"volume": "exact"}})"), "grid.volume",
             "\"exact\" is not one of \"paper\", \"centered\"");
  checkError(json::parse(R"({"terrain": {"type": "plate"}})"), "terrain.type", "is not one of");
  checkError(json::parse(R"({"tool": {"motion": {"type": "keyframes", "keyframes": {"t": 0}}}})"),
             "tool.motion.keyframes", "expected an array of objects");
  checkError(json::parse(R"({"tool": {"motion": {"type": "keyframes", "keyframes": [3]}}})"),
             "tool.motion.keyframes[0]", "expected an object");
  checkError(json::parse("[1, 2]"), "", "must hold a JSON object");
  // Integral floats are integers.
  CHECK(loadSceneJson(json::parse(R"({"particles": {"max_count": 100.0}})"), "").particles.max_count == 100);
}

TEST_CASE("a camera the renderer's floats make one point, and a ground above the grid, are refused at their keys") {
  // 2.0000001 and 2 differ by 1e-7 m in double (the key's test takes 1e-9), but a float's step
  // at 2 is 2.4e-7: the renderer saw eye == target and the run failed with "render: degenerate
  // camera (eye == target, or up parallel to the view)", naming no key.
  REQUIRE(2.0000001 - 2.0 > 1e-9);
  REQUIRE(float(2.0000001) == 2.0f);
  checkError(json::parse(R"({"render": {"enabled": true, "camera": {"eye": [2, 0, 0.5], "target": [2.0000001, 0, 0.5]}}})"),
             "render.camera.target", "single precision");
  // The renderer's floats are relative to the grid's float origin (SparseGrid::floatOrigin):
  // a camera 1e11 m out, over a grid there, is taken; over the default grid near the world
  // origin its floats are 8192 m apart, eye and target share x and y, and the view is along up.
  const json far_grid = json::parse(R"({"grid": {"min": [1e11, 1e11, -2], "max": [1.0000000001e11, 1.0000000001e11, 1]},
      "tool": {"pose": {"position": [1.00000000005e11, 1.00000000005e11, -0.5]}},
      "render": {"enabled": true, "camera": {"eye": [99999999996, 99999999991, 5], "target": [1.00000000005e11, 1.00000000005e11, -0.3]}}})");
  CHECK_NOTHROW(loadSceneJson(far_grid, kScenes));
  json near_grid = far_grid;
  near_grid.erase("grid");
  near_grid.erase("tool");
  checkError(near_grid, "render.camera.up", "single precision");
  // A scene that does not render is not held to its camera: the grid far out with the default
  // camera at the world origin is taken (a check that ignored render.enabled refused it).
  json far_no_frames = far_grid;
  far_no_frames.erase("render");
  CHECK_NOTHROW(loadSceneJson(far_no_frames, kScenes));
  near_grid["render"]["enabled"] = false;
  CHECK_NOTHROW(loadSceneJson(near_grid, kScenes));
  // 1e-6 m apart is 4 float steps at 2: taken.
  CHECK_NOTHROW(loadSceneJson(json::parse(R"({"render": {"enabled": true, "camera": {"eye": [2, 0, 0.5], "target": [2.000001, 0, 0.5]}}})"), kScenes));
  // The default grid ends at z = 1 m: a plane or a dome's plane above it fills the top vertex
  // layer with soil, and the cut found no surface (0 N; 356 kN with the ground at z = 1 m).
  checkError(json::parse(R"({"terrain": {"type": "plane", "height": 1.01}})"), "terrain.height", "above grid.max z");
  checkError(json::parse(R"({"terrain": {"type": "dome", "height": 1.5}})"), "terrain.height", "above grid.max z");
  CHECK_NOTHROW(loadSceneJson(json::parse(R"({"terrain": {"type": "plane", "height": 1.0}})"), kScenes));
  // A heightmap whose lower end maps above the grid lies above it everywhere.
  checkError(json::parse(R"({"terrain": {"type": "heightmap", "path": "assets/bump.pgm", "height_range": [1.2, 1.5]}})"),
             "terrain.height_range", "above grid.max z");
  CHECK_NOTHROW(loadSceneJson(
      json::parse(R"({"terrain": {"type": "heightmap", "path": "assets/bump.pgm", "height_range": [1.2, 0.5]}})"), kScenes));
}

TEST_CASE("values out of range are rejected") {
  checkError(json::parse(R"({"soil": {"phi_deg": 95}})"), "soil.phi_deg", "95 is outside [0, 89]");
  checkError(json::parse(R"({"dt": 0})"), "dt", "0 is outside (0, inf)");
  checkError(json::parse(R"({"duration": -1})"), "duration", "-1 is outside (0, inf)");
  checkError(json::parse(R"({"grid": {"dx": -0.1}})"), "grid.dx", "outside (0, inf)");
  checkError(json::parse(R"({"soil": {"gamma": -1}})"), "soil.gamma", "outside [0, inf)");
  checkError(json::parse(R"({"render": {"camera": {"fov_deg": 180}}})"), "render.camera.fov_deg",
             "180 is outside [0.01, 179]");
  // Values the renderer's float projection cannot take are refused at the key (179.9999999
  // rounded to 180 there, and the renderer said "fov_deg must be in (0, 180), got 180").
  checkError(json::parse(R"({"render": {"camera": {"fov_deg": 179.9999999}}})"), "render.camera.fov_deg",
             "outside [0.01, 179]");
  checkError(json::parse(R"({"render": {"camera": {"fov_deg": 1e-300}}})"), "render.camera.fov_deg", "outside");
  // A dt so small that duration / dt is beyond a double: the step count is infinite, not NaN.
  checkError(json::parse(R"({"dt": 5e-324})"), "dt", "inf steps");
  // Slices more than twice the tool's width (a plate of the default 5 m): refused.
  checkError(json::parse(R"({"cutting": {"slice_width": 10.5}})"), "cutting.slice_width", "more than twice the 5 m wide tool");
  CHECK(loadSceneJson(json::parse(R"({"cutting": {"slice_width": 10}})"), "").cutting.slice_width == 10.0);
  // A particle of 1e-9 m: 10^9 surcharge bins per slice (8 GB), then an overflowing velocity.
  checkError(json::parse(R"({"particles": {"radius": 1e-9}})"), "particles.radius", "outside [0.001, 1e+12]");
  // c1 = 0 made every kinematic force 0 (the approach gate tanh(c1 v)): refused.
  checkError(json::parse(R"({"soil": {"c1": 0}})"), "soil.c1", "0 is outside (0, inf)");
  checkError(json::parse(R"({"render": {"width": 0}})"), "render.width", "0 is outside [1, 4096]");
  checkError(json::parse(R"({"terrain": {"type": "heightmap", "path": "assets/bump.pgm", "size": [1, 0]}})"),
             "terrain.size", "component 1 of [1,0] is outside (0, inf)");
  // The bounds themselves are allowed where the interval is closed.
  CHECK(loadSceneJson(json::parse(R"({"soil": {"phi_deg": 89, "delta_deg": 0}})"), "").soil.delta == 0.0);
}

TEST_CASE("keys of a type other than the chosen one are rejected") {
  checkError(json::parse(R"({"terrain": {"type": "plane", "radius": 3}})"), "terrain.radius",
             "only valid when terrain.type is \"dome\" (it is \"plane\")");
  checkError(json::parse(R"({"terrain": {"center": [0, 0]}})"), "terrain.center", "(it is \"plane\")");
  checkError(json::parse(R"({"terrain": {"type": "mesh", "path": "assets/wedge.obj", "height": 0}})"),
             "terrain.height", "only valid when terrain.type is \"plane\" or \"dome\"");
  checkError(json::parse(R"({"tool": {"shape": {"type": "box", "width": 1}}})"), "tool.shape.width",
             "only valid when tool.shape.type is \"plate\" or \"bucket\" (it is \"box\")");
  checkError(json::parse(R"({"tool": {"shape": {"height": 1}}})"), "tool.shape.height",
             "only valid when tool.shape.type is \"bucket\" (it is \"plate\")");
  checkError(json::parse(R"({"tool": {"motion": {"type": "joints", "velocity": [1, 0, 0]}}})"),
             "tool.motion.velocity", "only valid when tool.motion.type is \"linear\" (it is \"joints\")");
  checkError(json::parse(R"({"tool": {"motion": {"keyframes": []}}})"), "tool.motion.keyframes",
             "only valid when tool.motion.type is \"keyframes\"");
  // A bad type is the fault, whichever key comes first (the siblings it rules out were
  // reported instead: terrain.height "only valid when terrain.type is ...").
  checkError(json::parse(R"({"terrain": {"type": "hill", "height": 0}})"), "terrain.type",
             "\"hill\" is not one of");
  checkError(json::parse(R"({"terrain": {"height": 0, "type": "hill"}})"), "terrain.type", "is not one of");
  checkError(json::parse(R"({"tool": {"shape": {"type": "cone", "length": 2}}})"), "tool.shape.type",
             "\"cone\" is not one of");
  checkError(json::parse(R"({"tool": {"shape": {"type": 3, "width": 2}}})"), "tool.shape.type", "expected");
}

TEST_CASE("missing required keys and files are rejected") {
  checkError(json::parse(R"({"terrain": {"type": "heightmap"}})"), "terrain.path", "missing required key");
  checkError(json::parse(R"({"tool": {"motion": {"type": "keyframes"}}})"), "tool.motion.keyframes",
             "missing required key");
  checkError(json::parse(R"({"tool": {"motion": {"type": "keyframes", "keyframes": []}}})"),
             "tool.motion.keyframes", "needs at least 1 element");
  checkError(json::parse(R"({"tool": {"motion": {"type": "keyframes", "keyframes": [{"pose": {}}]}}})"),
             "tool.motion.keyframes[0].t", "missing required key");
  checkError(json::parse(R"({"tool": {"motion": {"type": "joints", "joints": [{"rates": [{"t": 0, "rate_deg_s": 1}]}]}}})"),
             "tool.motion.joints[0].pivot", "missing required key");
  const SceneError e = errorOf(json::parse(R"({"terrain": {"type": "mesh", "path": "assets/nope.obj"}})"));
  CHECK(e.keyPath() == "terrain.path");
  CHECK(std::string(e.what()).find("file not found: " + kScenes + "/assets/nope.obj") != std::string::npos);
  checkError(json::parse(R"({"tool": {"shape": {"type": "mesh", "path": "missing.obj"}}})"), "tool.shape.path",
             "file not found");
  checkError(json::parse(R"({"tool": {"shape": {"type": "mesh", "path": ""}}})"), "tool.shape.path",
             "expected a file path");
  // What is there when it is not a file: a folder, a device (both read "file not found" before).
  checkError(json::parse(R"({"terrain": {"type": "mesh", "path": "assets"}})"), "terrain.path",
             "is a folder, not a file: " + kScenes + "/assets");
  checkError(json::parse(R"({"terrain": {"type": "heightmap", "path": "/dev/null"}})"), "terrain.path",
             "is not a regular file (a device, pipe or socket): /dev/null");
  // Paths are relative to the scene file's directory, absolute after loading.
  const Scene s = loadScene(kScenes + "/heightmap.json");
  CHECK(s.terrain.path == kScenes + "/assets/bump.pgm");
  REQUIRE(s.tool.shape.mesh());
  CHECK(s.tool.shape.mesh()->path == kScenes + "/assets/wedge.obj");
  CHECK(s.terrain.size == Vec2(4, 4));
  CHECK(s.terrain.height_range == Vec2(-0.5, 0.5));
}

TEST_CASE("duplicate keys and syntax errors are rejected with their place") {
  auto message = [](const std::string& file) {
    try {
      loadScene(kScenes + "/" + file);
    } catch (const SceneError& e) {
      return std::pair<std::string, std::string>(e.keyPath(), e.what());
    }
    return std::pair<std::string, std::string>("", "loaded");
  };
  auto [p1, m1] = message("duplicate_key.json");
  CAPTURE(m1);
  CHECK(p1 == "tool.motion.joints[1].rates[0].t");
  CHECK(m1.find("duplicate key") != std::string::npos);
  CHECK(m1.find("duplicate_key.json") != std::string::npos);
  auto [p2, m2] = message("duplicate_top.json");
  CHECK(p2 == "dt");
  auto [p3, m3] = message("syntax_error.json");
  CAPTURE(m3);
  CHECK(m3.find("syntax_error.json") != std::string::npos);
  CHECK(m3.find("line 4, column") != std::string::npos);
  auto [p4, m4] = message("no_such_scene.json");
  CHECK(m4.find("cannot open scene file") != std::string::npos);
}

TEST_CASE("a bucket's sizes: loaded into its own shape, and rejected where they leave no cavity") {
  const Scene s = loadSceneJson(
      json::parse(R"({"tool": {"shape": {"type": "bucket", "width": 1.2, "length": 0.9, "height": 0.7, "thickness": 0.04}}})"), "");
  REQUIRE(s.tool.shape.bucket());
  CHECK(s.tool.shape.bucket()->width == 1.2);
  CHECK(s.tool.shape.bucket()->length == 0.9);
  CHECK(s.tool.shape.bucket()->height == 0.7);
  CHECK(s.tool.shape.bucket()->thickness == 0.04);
  checkError(json::parse(R"({"tool": {"shape": {"type": "bucket", "height": 0}}})"), "tool.shape.height",
             "0 is outside (0, inf)");
  checkError(json::parse(R"({"tool": {"shape": {"type": "bucket", "width": 0.1, "thickness": 0.05}}})"),
             "tool.shape.thickness", "width must exceed twice the thickness");
  checkError(json::parse(R"({"tool": {"shape": {"type": "bucket", "length": 0.05, "thickness": 0.05}}})"),
             "tool.shape.thickness", "length must exceed the thickness");
  // The slice count is bounded by the bucket's width as by a plate's.
  checkError(json::parse(R"({"tool": {"shape": {"type": "bucket", "width": 1}}, "cutting": {"slice_width": 1e-7}})"),
             "cutting.slice_width", "more than 100000 slices");
  // The plate takes the same three keys without the cavity's conditions.
  CHECK(loadSceneJson(json::parse(R"({"tool": {"shape": {"width": 0.1, "thickness": 0.05}}})"), "").tool.shape.plate());
}

TEST_CASE("weightless soil: the derived particle density 0 loads back without particles, and is refused with them") {
  // soil.gamma = 0 makes the default particles.density = gamma / |g| = 0. Its
  // scene.resolved.json holds that 0 and must load back (it was refused: density > 0), while
  // particles of no mass, which Bullet takes for static bodies, must not be spawned.
  const Scene a = loadSceneJson(json::parse(R"({"soil": {"gamma": 0}})"), "");
  CHECK(a.particles.density == 0.0);
  const json r = resolvedJson(a);
  Scene b;
  REQUIRE_NOTHROW(b = loadSceneJson(json::parse(r.dump()), ""));
  requireSameScene(a, b);
  checkError(json::parse(R"({"soil": {"gamma": 0}, "particles": {"enabled": true}})"), "particles.density",
             "a particle needs a mass");
  checkError(json::parse(R"({"particles": {"enabled": true, "density": 0}})"), "particles.density",
             "a particle needs a mass");
  CHECK_NOTHROW(loadSceneJson(json::parse(R"({"soil": {"gamma": 0}, "particles": {"enabled": true, "density": 1}})"), ""));
}

TEST_CASE("a gravity so small that the derived particle density exceeds 1e12 is refused at load, naming both") {
  // gamma / |g| = 17658 / 1e-9 = 1.77e13 kg/m^3 was accepted, written into scene.resolved.json,
  // and that file was then refused (every number within 1e12).
  checkError(json::parse(R"({"gravity": [0, 0, -1e-9]})"), "particles.density",
             "soil.gamma / |gravity| = 17658 / 1e-09) exceeds 1e+12; set particles.density, or a larger |gravity|");
  // Just inside: gamma / |g| = 1e12 exactly is accepted, and its resolved scene loads back.
  const Scene a = loadSceneJson(json::parse(R"({"soil": {"gamma": 1000}, "gravity": [0, 0, -1e-9]})"), "");
  CHECK(a.particles.density == doctest::Approx(1e12).epsilon(1e-15));
  // An explicit density is the way out, particles or not.
  const Scene b = loadSceneJson(json::parse(R"({"gravity": [0, 0, -1e-9], "particles": {"density": 1800}})"), "");
  CHECK(b.particles.density == 1800.0);
  Scene c;
  REQUIRE_NOTHROW(c = loadSceneJson(json::parse(resolvedJson(b).dump()), ""));
  requireSameScene(b, c);
}

TEST_CASE("a dynamic tool's mass below Bullet's single precision is refused (it became a static body)") {
  checkError(json::parse(R"({"tool": {"motion": {"type": "dynamic", "mass": 1e-46}}})"), "tool.motion.mass",
             "1e-46 is outside [1e-20, inf)");
  checkError(json::parse(R"({"tool": {"motion": {"type": "dynamic", "mass": 1e-21}}})"), "tool.motion.mass",
             "outside [1e-20, inf)");
  CHECK(loadSceneJson(json::parse(R"({"tool": {"motion": {"type": "dynamic", "mass": 1e-20}}})"), "").tool.motion.mass ==
        1e-20);
}

TEST_CASE("a scene file that is a device is refused unread") {
  // /dev/zero was read until std::bad_alloc; a FIFO blocked the run until a second signal.
  try {
    (void)loadScene("/dev/null");
    FAIL("no error");
  } catch (const SceneError& e) {
    CHECK(std::string(e.what()).find("scene file /dev/null is not a regular file (a device, pipe or socket)") !=
          std::string::npos);
  }
}

TEST_CASE("cross-field checks") {
  checkError(json::parse(R"({"grid": {"min": [0, 0, 0], "max": [1, 0, 1]}})"), "grid.max",
             "component 1 (0) must exceed grid.min's (0)");
  checkError(json::parse(R"({"tool": {"pose": {"normal": [0, 1, 0], "width_axis": [0, 2, 0]}}})"),
             "tool.pose.width_axis", "parallel to the normal");
  checkError(json::parse(R"({"tool": {"pose": {"normal": [0, 0, 0]}}})"), "tool.pose.normal", "must not be zero");
  checkError(json::parse(R"({"tool": {"pose": {"normal": [0, 0, 1], "rpy_deg": [0, 0, 0]}}})"),
             "tool.pose.rpy_deg", "give the orientation once");
  checkError(json::parse(R"({"tool": {"pose": {"quat": [0, 0, 0, 0]}}})"), "tool.pose.quat", "zero length");
  checkError(json::parse(R"({"tool": {"motion": {"type": "keyframes", "keyframes": [{"t": 1}, {"t": 1}]}}})"),
             "tool.motion.keyframes[1].t", "1 is not after the previous keyframe's t (1)");
  checkError(json::parse(R"({"tool": {"motion": {"type": "keyframes", "keyframes": [
               {"t": 0}, {"t": 1, "pose": {"width_axis": [0.866, 0, 0.5]}}]}}})"),
             "tool.motion.keyframes[1].pose.width_axis", "parallel to the normal");
  checkError(json::parse(R"({"tool": {"motion": {"type": "joints", "joints": [{"pivot": [0, 0, 0],
               "rates": [{"t": 0, "rate_deg_s": 1}, {"t": -1, "rate_deg_s": 2}]}]}}})"),
             "tool.motion.joints[0].rates[1].t", "is not after the previous entry's t (0)");
  checkError(json::parse(R"({"tool": {"motion": {"type": "joints", "joints": [{"pivot": [0, 0, 0],
               "axis": [0, 0, 0], "rates": [{"t": 0, "rate_deg_s": 1}]}]}}})"),
             "tool.motion.joints[0].axis", "must not be zero");
  checkError(json::parse(R"({"tool": {"shape": {"type": "box", "min": [0, 0, 0], "max": [1, 1, 0]}}})"),
             "tool.shape.max", "component 2 must exceed");
  checkError(json::parse(R"({"gravity": [0, 0, 0]})"), "gravity", "must not be zero");
  checkError(json::parse(R"({"render": {"camera": {"eye": [1, 1, 1], "target": [1, 1, 1]}}})"),
             "render.camera.target", "must differ");
  checkError(json::parse(R"({"render": {"camera": {"eye": [0, 0, 5], "target": [0, 0, 0]}}})"),
             "render.camera.up", "parallel to the viewing direction");
}

TEST_CASE("keyframe poses inherit absent keys from tool.pose") {
  const Scene s = loadSceneJson(variants()[1], kScenes);
  const auto& k = s.tool.motion.keyframes;
  REQUIRE(k.size() == 4);
  const Pose tool = s.tool.pose.pose();
  CHECK(k[0].pose.position == tool.position);
  CHECK((k[0].pose.rotation.coeffs() - tool.rotation.coeffs()).norm() < 1e-15);
  CHECK(k[2].pose.position == tool.position);
  CHECK(k[1].pose.position == Vec3(2, 0, -0.4));
  const Quat q2 = Quat(0.9, 0.1, -0.3, 0.2).normalized();
  CHECK((k[2].pose.rotation.coeffs() - q2.coeffs()).norm() < 1e-15);
  // Keyframe 3 keeps tool.pose's width axis with its own normal.
  const Quat q3 = toolFrame(Vec3(0.7, 0.1, 0.7), s.tool.pose.width_axis);
  CHECK((k[3].pose.rotation.coeffs() - q3.coeffs()).norm() < 1e-15);
}

TEST_CASE("--set overrides go through the same validation") {
  const json base = json::parse(R"({"soil": {"phi_deg": 35}, "tool": {"motion": {"type": "joints", "joints": [
      {"pivot": [0, 0, 1], "rates": [{"t": 0, "rate_deg_s": 1}]}]}}})");
  const Scene s = loadSceneJson(base, "",
                                {"soil.phi_deg=30", "grid.dx=0.1", "name=run 7", "render.camera.fov_deg=60",
                                 "tool.motion.joints.0.pivot=[1,2,3]", "tool.motion.joints[0].rates.1={\"t\":2,\"rate_deg_s\":-1}",
                                 "grid.min=[-1,-1,-1]", "grid.min.2=-3", "description=12", "particles.enabled=true"});
  CHECK(s.soil.phi == 30.0 * (kPi / 180.0));
  CHECK(s.grid.dx == 0.1);
  CHECK(s.name == "run 7");
  CHECK(s.description == "12");
  CHECK(s.render.camera.fov_deg == 60.0);
  CHECK(s.tool.motion.joints[0].pivot == Vec3(1, 2, 3));
  CHECK(s.tool.motion.joints[0].schedule_t == std::vector<double>{0.0, 2.0});
  CHECK(s.grid.min == Vec3(-1, -1, -3));
  CHECK(s.particles.enabled);
  // Enums and other strings need no quotes; a type switch enables that type's keys.
  const Scene d = loadSceneJson(json::object(), "", {"terrain.type=dome", "terrain.radius=3"});
  CHECK(d.terrain.type == TerrainType::Dome);
  CHECK(d.terrain.radius == 3.0);
  // The same errors as in a file.
  checkError(json::object(), "soil.phi_deg", "95 is outside [0, 89]", {"soil.phi_deg=95"});
  checkError(json::object(), "grid.dx", "expected a number, got \"abc\"", {"grid.dx=abc"});
  checkError(json::object(), "terrain.radius", "only valid when terrain.type is \"dome\"", {"terrain.radius=3"});
  checkError(json::object(), "soil.phii_deg", "unknown key (did you mean 'phi_deg'?)", {"soil.phii_deg=3"});
  checkError(json::object(), "grid.dx.y", "has no keys inside it", {"grid.dx.y=3"});
  checkError(base, "tool.motion.joints.3.pivot", "past the end", {"tool.motion.joints.3.pivot=[0,0,0]"});
  checkError(json::object(), "", "expects key.path=value", {"grid.dx"});
  checkError(json::object(), "", "expects key.path=value", {"=3"});
  // A last empty component: "dt." set dt, while ".dt" and "grid..dx" were refused.
  checkError(json::object(), "dt.", "--set: empty path component", {"dt.=0.1"});
  checkError(json::object(), ".dt", "--set: empty path component", {".dt=0.1"});
  checkError(json::object(), "grid..dx", "--set: empty path component", {"grid..dx=0.1"});
  checkError(json::object(), "grid.min[]", "--set: empty path component", {"grid.min[]=1"});
  checkError(json::object(), "]", "--set: empty path component", {"]=1"});
  // A string key given an object or an array: refused (it became the text '{"a":1}'), while a
  // number stays the text ("--set name=123" names the scene "123").
  checkError(json::object(), "name", "--set: expected a string, got {\"a\":1}", {"name={\"a\":1}"});
  checkError(json::object(), "terrain.type", "--set: expected a string, got [1]", {"terrain.type=[1]"});
  CHECK(loadSceneJson(json::object(), "", {"name=123"}).name == "123");
  CHECK(loadSceneJson(json::object(), "", {"name=\"{\\\"a\\\":1}\""}).name == "{\"a\":1}");
}
