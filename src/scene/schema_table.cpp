// The table of scene keys (docs/model.md sections 4 and 10). Each row: path, JSON kind, unit, allowed
// range / values, the type it belongs to, its meaning, and its binding to the Scene member
// (`field`, `angle`, `choice`, `asset`: one accessor each). The default of a bound row is not
// written here: build() reads it from a default-constructed Scene through the binding, so the
// member initialiser of the module's config header is the only default.
#include <limits>
#include <type_traits>
#include <utility>

#include "core/error.h"
#include "levelset/sparse_grid.h"
#include "scene/scene.h"
#include "scene/scene_values.h"
#include "scene/schema.h"

namespace terracut::schema {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

using nlohmann::json;
using scene_values::arr;

// Member value <-> JSON for the bound member types.
json toJson(double v) { return v; }
json toJson(int v) { return v; }
json toJson(bool v) { return v; }
json toJson(const std::string& v) { return v; }
json toJson(const Vec2& v) { return arr(v); }
json toJson(const Vec3& v) { return arr(v); }
void fromJson(const json& j, double& v) { v = j.get<double>(); }
void fromJson(const json& j, int& v) { v = static_cast<int>(j.get<double>()); }  // validated integral
void fromJson(const json& j, bool& v) { v = j.get<bool>(); }
void fromJson(const json& j, std::string& v) { v = j.get<std::string>(); }
void fromJson(const json& j, Vec2& v) { v = scene_values::vec2(j); }
void fromJson(const json& j, Vec3& v) { v = scene_values::vec3(j); }

// The member a row binds: a generic lambda `[](auto& s) -> auto& { return s.a.b; }`, called
// with a Scene (reading) or a const Scene (writing, defaults).
#define TC_MEMBER(expr) [](auto& s) -> auto& { return s.expr; }
// A member of one alternative of the tool shape variant (valid only when that shape is chosen).
#define TC_SHAPE(Alt, m) [](auto& s) -> auto& { return std::get<Alt>(s.tool.shape.shape).m; }
// A field that the plate and the bucket share (tool.shape.width, length, thickness).
#define TC_PLATE_OR_BUCKET(m)                                                     \
  [](auto& s) -> auto& {                                                          \
    if (auto* b = std::get_if<BucketShape>(&s.tool.shape.shape)) return b->m;     \
    return std::get<PlateShape>(s.tool.shape.shape).m;                            \
  }

// Fluent editing of the entry just appended, so that each key reads as one sentence.
class Def {
 public:
  explicit Def(Key& k) : k_(k) {}
  Def& unit(const std::string& u) { k_.unit = u; return *this; }
  Def& def(const json& v) { k_.default_value = v; return *this; }
  Def& text(const std::string& t) { k_.default_text = t; return *this; }
  Def& range(double lo, double hi, bool lo_open = false, bool hi_open = false) {
    k_.has_range = true;
    k_.lo = lo;
    k_.hi = hi;
    k_.lo_open = lo_open;
    k_.hi_open = hi_open;
    return *this;
  }
  Def& positive() { return range(0.0, kInf, true, true); }
  Def& nonNegative() { return range(0.0, kInf, false, true); }
  Def& minItems(int n) { return range(n, kInf, false, true); }
  Def& choices(const std::vector<std::string>& c) { k_.choices = c; return *this; }
  Def& when(const std::string& key, const std::vector<std::string>& values) {
    k_.when_key = key;
    k_.when_values = values;
    return *this;
  }
  Def& required() { k_.required = true; return *this; }
  Def& desc(const std::string& d) { k_.description = d; return *this; }

  /// Bind to a member: read and written as it is.
  template <class Ref>
  Def& field(Ref ref) {
    k_.get = [ref](const Scene& s) { return toJson(ref(s)); };
    k_.set = [ref](Scene& s, const json& v, const std::string&) { fromJson(v, ref(s)); };
    return *this;
  }
  /// Bind to a member that is written only (read by the enclosing object's row).
  template <class Ref>
  Def& out(Ref ref) {
    k_.get = [ref](const Scene& s) { return toJson(ref(s)); };
    return *this;
  }
  /// Bind to an angle member [rad] given in degrees in files: the one place the `_deg`
  /// conversion happens.
  template <class Ref>
  Def& angle(Ref ref) {
    unit("deg");
    k_.get = [ref](const Scene& s) { return json(degFromRad(ref(s))); };
    k_.set = [ref](Scene& s, const json& v, const std::string&) { ref(s) = radFromDeg(v.get<double>()); };
    return *this;
  }
  /// Bind to an enum member: the file's names in enumerator order; also the row's choices.
  template <class Ref, class E>
  Def& choice(Ref ref, const std::vector<std::pair<std::string, E>>& names) {
    k_.choices.clear();
    for (const auto& n : names) k_.choices.push_back(n.first);
    k_.get = [ref, names](const Scene& s) {
      for (const auto& n : names)
        if (n.second == ref(s)) return json(n.first);
      return json();
    };
    k_.set = [ref, names](Scene& s, const json& v, const std::string&) {
      for (const auto& n : names)
        if (n.first == v.get<std::string>()) ref(s) = n.second;
    };
    return *this;
  }
  /// Bind to an asset path member: relative to the scene file's directory in files, absolute
  /// in the scene; the file must exist.
  template <class Ref>
  Def& asset(Ref ref) {
    k_.get = [ref](const Scene& s) { return json(ref(s)); };
    const std::string key = k_.path;
    k_.set = [ref, key](Scene& s, const json& v, const std::string& base_dir) {
      ref(s) = scene_values::resolveAsset(v.get<std::string>(), base_dir, key);
    };
    return *this;
  }
  /// A check across keys, run after this row's value is stored (the rows it compares with
  /// come earlier in the table).
  Def& check(std::function<void(const Scene&)> c) {
    auto set = k_.set;
    k_.set = [set, c](Scene& s, const json& v, const std::string& base_dir) {
      set(s, v, base_dir);
      c(s);
    };
    return *this;
  }
  /// A default computed from other keys when the key is absent (`text` names it in the docs).
  Def& derived(const std::string& text, std::function<void(Scene&)> fn) {
    k_.default_text = text;
    k_.derive = std::move(fn);
    return *this;
  }
  /// Custom binding (rows whose value is more than one member).
  Def& bind(decltype(Key::get) get, decltype(Key::set) set) {
    k_.get = std::move(get);
    k_.set = std::move(set);
    return *this;
  }

 private:
  Key& k_;
};

const std::vector<std::pair<std::string, VelocityBeta>> kVelocityBetaNames = {
    {"static", VelocityBeta::Static}, {"previous", VelocityBeta::Previous},
    {"fixed_point", VelocityBeta::FixedPoint}};
const std::vector<std::pair<std::string, SlopeWindowMode>> kSlopeWindowNames = {
    {"wedge", SlopeWindowMode::Wedge}, {"fixed", SlopeWindowMode::Fixed}};
const std::vector<std::pair<std::string, VolumeEstimator>> kVolumeNames = {
    {"paper", VolumeEstimator::Paper}, {"centered", VolumeEstimator::Centered}};
const std::vector<std::pair<std::string, TerrainType>> kTerrainNames = {
    {"plane", TerrainType::Plane}, {"dome", TerrainType::Dome},
    {"heightmap", TerrainType::Heightmap}, {"mesh", TerrainType::Mesh}};
const std::vector<std::pair<std::string, MotionType>> kMotionNames = {
    {"linear", MotionType::Linear}, {"keyframes", MotionType::Keyframes},
    {"joints", MotionType::Joints}, {"dynamic", MotionType::Dynamic}};

[[noreturn]] void notGreater(const std::string& key, int a, const std::string& msg) {
  throw SceneError(key, "component " + std::to_string(a) + msg);
}

// tool.shape.type selects the alternative of the shape variant; choosing another one starts
// from that alternative's defaults.
Def toolShapeType(Def d) {
  static const std::vector<std::string> names = {"plate", "box", "mesh", "bucket"};  // ToolShapeType order
  d.choices(names).bind(
      [](const Scene& s) { return json(names[s.tool.shape.shape.index()]); },
      [](Scene& s, const json& v, const std::string&) {
        const std::string n = v.get<std::string>();
        auto& shape = s.tool.shape.shape;
        if (n == names[shape.index()]) return;
        if (n == "plate") shape = PlateShape{};
        if (n == "box") shape = BoxShape{};
        if (n == "mesh") shape = MeshShape{};
        if (n == "bucket") shape = BucketShape{};
      });
  return d;
}

// Appends a row; the Def edits it (finish it before the next append: push_back may move rows).
Def appendRow(std::vector<Key>& t, const std::string& path, Kind kind) {
  t.push_back(Key{});
  t.back().path = path;
  t.back().kind = kind;
  return Def(t.back());
}

// The pose keys shared by tool.pose and each keyframe's pose.
void addPoseKeys(std::vector<Key>& t, const std::string& prefix, bool keyframe) {
  auto add = [&](const std::string& name, Kind kind) {
    t.push_back(Key{});
    t.back().path = prefix + "." + name;
    t.back().kind = kind;
    return Def(t.back());
  };
  // Each Def is finished before the next add(): push_back may move the entries.
  const std::string inherit = keyframe ? " Absent: the value of tool.pose." : "";
  auto vecDefault = [&](Def d, const char* name, Vec3 PoseConfig::*member) {
    if (keyframe) {
      d.text(std::string("tool.pose.") + name);
    } else {
      d.out([member](auto& s) -> auto& { return s.tool.pose.*member; });
    }
  };
  vecDefault(add("position", Kind::Vec3).unit("m").desc(
                 "World position of the tool origin (the centre of the cutting edge)." + inherit),
             "position", &PoseConfig::position);
  vecDefault(add("normal", Kind::Vec3).desc(
                 "World direction of the tool's front normal (local +z, out of the cutting "
                 "face). Must not be zero." + inherit),
             "normal", &PoseConfig::normal);
  vecDefault(add("width_axis", Kind::Vec3).desc(
                 "World direction of the tool's width (local +x); re-orthogonalised against "
                 "`normal`. Must not be parallel to it." + inherit),
             "width_axis", &PoseConfig::width_axis);
  add("rpy_deg", Kind::Vec3).unit("deg").text("none").desc(
      "Alternative to normal/width_axis: roll, pitch, yaw of the tool frame, "
      "R = Rz(yaw) Ry(pitch) Rx(roll) (local to world); [0, 0, 0] puts the width along world x "
      "and the normal along world z. Not together with normal, width_axis or quat.");
  add("quat", Kind::Vec4).text("none").desc(
      "Alternative to normal/width_axis: quaternion [w, x, y, z] of the tool frame (local to "
      "world), normalised when not unit. Not together with normal, width_axis or rpy_deg.");
}

// The default of every bound row: its member in a default-constructed Scene (with the
// row's first `when` value chosen, so that a box key reads BoxShape{}'s member).
void fillBoundDefaults(std::vector<Key>& t) {
  for (Key& k : t) {
    if (!k.get || k.required || !k.default_text.empty() || k.kind == Kind::ObjectArray) continue;
    Scene d;
    if (!k.when_key.empty()) {
      for (const Key& w : t) {
        if (w.path == k.when_key) w.set(d, json(k.when_values.front()), "");
      }
    }
    k.default_value = k.get(d);
  }
}

void topLevelKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- top level ----
  add("name", Kind::String).field(TC_MEMBER(name)).desc("Name of the scene, copied into the logs.");
  add("description", Kind::String).field(TC_MEMBER(description)).desc("Free text: what the scene is for.");
  add("dt", Kind::Number).unit("s").field(TC_MEMBER(dt)).positive().desc("Time step.");
  add("duration", Kind::Number).unit("s").field(TC_MEMBER(duration)).positive().desc(
      "Simulated time; the run takes ceil(duration / dt) steps.");
  add("gravity", Kind::Vec3).unit("m/s^2").field(TC_MEMBER(gravity))
      .check([](const Scene& s) {
        if (!(s.gravity.norm() > 0.0)) throw SceneError("gravity", "must not be zero");
      })
      .desc(
      "Gravity vector (world frame, z up). Must not be zero.");
}

void gridKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- grid ----
  add("grid", Kind::Object).desc("The level set grid.");
  add("grid.dx", Kind::Number).unit("m").field(TC_MEMBER(grid.dx)).positive().desc(
      "Grid spacing; the signed distance band is clamped to [-dx, dx].");
  add("grid.min", Kind::Vec3).unit("m").field(TC_MEMBER(grid.min)).desc(
      "Lower corner of the simulated region (world).");
  add("grid.max", Kind::Vec3).unit("m").field(TC_MEMBER(grid.max))
      .check([](const Scene& s) {
        for (int a = 0; a < 3; ++a) {
          if (!(s.grid.max[a] > s.grid.min[a])) {
            notGreater("grid.max", a, " (" + formatNumber(s.grid.max[a]) + ") must exceed grid.min's (" +
                                          formatNumber(s.grid.min[a]) + ")");
          }
        }
      })
      .desc(
      "Upper corner of the simulated region; every component greater than grid.min's. The grid's "
      "last vertex lies at it, or up to a cell beyond it where grid.max - grid.min is not a whole "
      "number of cells (ceil((max - min) / dx) + 1 vertices per axis).");
  add("grid.volume", Kind::Enum).choice(TC_MEMBER(grid.volume), kVolumeNames).desc(
      "Per-vertex volume estimator: `paper` is Eq. 4 (V = -f/dx dx^3 where f < 0, under-counts "
      "about half a cell per unit of surface area); `centered` the unbiased cell fraction "
      "clamp(1/2 - f/dx, 0, 1) dx^3.");
}

void terrainKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- terrain ----
  add("terrain", Kind::Object).desc("Initial soil surface.");
  add("terrain.type", Kind::Enum).choice(TC_MEMBER(terrain.type), kTerrainNames)
      .desc("`plane`: soil below z = height; `dome`: the plane plus a spherical cap; "
            "`heightmap`: soil below a grey-level image; `mesh`: soil inside an OBJ mesh "
            "(signed distance by Baerentzen & Aanaes 2002).");
  add("terrain.height", Kind::Number).unit("m").field(TC_MEMBER(terrain.height)).when("terrain.type", {"plane", "dome"})
      .desc("Height of the ground plane; at most grid.max z (above it the soil fills the grid's top "
            "and its surface lies outside the grid).");
  add("terrain.center", Kind::Vec2).unit("m").field(TC_MEMBER(terrain.center)).when("terrain.type", {"dome"})
      .desc("Dome centre (x, y) on the plane.");
  add("terrain.radius", Kind::Number).unit("m").field(TC_MEMBER(terrain.radius)).positive()
      .when("terrain.type", {"dome"}).desc("Base radius of the spherical cap.");
  add("terrain.dome_height", Kind::Number).unit("m").field(TC_MEMBER(terrain.dome_height)).positive()
      .when("terrain.type", {"dome"}).desc("Height of the cap above the plane.");
  add("terrain.path", Kind::Path).required().asset(TC_MEMBER(terrain.path)).when("terrain.type", {"heightmap", "mesh"})
      .desc("Heightmap image (PNG/PGM) or OBJ mesh, relative to the scene file's directory.");
  add("terrain.size", Kind::Vec2).unit("m").field(TC_MEMBER(terrain.size)).positive()
      .when("terrain.type", {"heightmap"})
      .desc("Extent of the heightmap: it covers [0, sx] x [0, sy] in world x, y.");
  add("terrain.height_range", Kind::Vec2).unit("m").field(TC_MEMBER(terrain.height_range))
      .when("terrain.type", {"heightmap"})
      .desc("Grey level 0 maps to z0, full white to z1 (bilinear between pixels); the lower of the "
            "two at most grid.max z (a heightmap wholly above the grid has no surface in it).");
}

void soilKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- soil (docs/model.md section 4) ----
  add("soil", Kind::Object).desc("Soil strength and FEE model parameters (docs/model.md section 4).");
  add("soil.gamma", Kind::Number).unit("N/m^3").field(TC_MEMBER(soil.gamma)).nonNegative()
      .desc("Specific weight gamma (density times g).");
  add("soil.phi_deg", Kind::Number).angle(TC_MEMBER(soil.phi)).range(0.0, 89.0)
      .desc("Internal friction angle phi.");
  add("soil.c", Kind::Number).unit("Pa").field(TC_MEMBER(soil.c)).nonNegative().desc("Cohesion c.");
  add("soil.delta_deg", Kind::Number).angle(TC_MEMBER(soil.delta)).range(0.0, 89.0)
      .desc("Tool/soil friction angle delta (before the velocity effect of Eq. 3; the friction the blade "
            "transmits is bounded by the soil's, |delta'| <= phi).");
  add("soil.ca", Kind::Number).unit("Pa").field(TC_MEMBER(soil.ca)).nonNegative()
      .desc("Tool/soil adhesion c_a (before the velocity effect of Eq. 3).");
  add("soil.c1", Kind::Number).unit("s/m").field(TC_MEMBER(soil.c1)).positive()
      .desc("Velocity smoothing c_1 of Eq. 3: delta' = tanh(-c1 v_bw) delta (bounded to [-phi, phi]). Positive: at 0 the "
            "approach gate tanh(c1 v) of a kinematic tool is 0 too, and every force with it. Both smoothings act below "
            "c1 v of about 3 (3 cm/s at the default): a kinematic cut slower than that loses force with speed "
            "(experiments/flat_cut.json at 1 cm/s: 58 % of its normal force), so slow scenes (soil bins) raise c1 to "
            "at least 3 / v (docs/wedge_physics.md, \"Retreating and sliding slices\").");
  add("soil.k_sing", Kind::Number).unit("N/m").field(TC_MEMBER(soil.k_sing)).positive()
      .desc("Singular resistance per unit width at the nominal depth: the cap "
            "F_sing = k_sing d / nominal_depth used near singular wedges.");
  add("soil.nominal_depth", Kind::Number).unit("m").field(TC_MEMBER(soil.nominal_depth)).positive()
      .desc("Depth at which the singular resistance equals k_sing.");
}

void toolKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- tool ----
  add("tool", Kind::Object).desc("The cutting tool: shape, initial pose, motion.");
  add("tool.shape", Kind::Object).desc(
      "Tool geometry in its local frame: origin at the centre of the cutting edge, +x along "
      "the width, +y from the edge up the tool, +z the front normal (+y = +z x +x).");
  toolShapeType(add("tool.shape.type", Kind::Enum)).desc(
      "`plate`: the box x in [-width/2, width/2], y in [0, length], z in [-thickness, 0] (front "
      "face = cutting face); `box`: an axis-aligned local box; `mesh`: a closed OBJ mesh in "
      "local coordinates; `bucket`: an open bucket of plates, the plate as its floor (its inner "
      "face z = 0 cuts), a back wall at y = length and two side walls at x = +-width/2, all up "
      "to z = height; the soil that comes to rest in its cavity is carried (docs/model.md "
      "sections 6 and 10).");
  add("tool.shape.width", Kind::Number).unit("m").field(TC_PLATE_OR_BUCKET(width)).positive()
      .when("tool.shape.type", {"plate", "bucket"})
      .desc("Plate width (local x); a bucket's outer width.");
  add("tool.shape.length", Kind::Number).unit("m").field(TC_PLATE_OR_BUCKET(length)).positive()
      .when("tool.shape.type", {"plate", "bucket"})
      .desc("Plate length from the cutting edge up (local y); a bucket's floor from the cutting edge to "
            "the back of its back wall.");
  add("tool.shape.thickness", Kind::Number).unit("m").field(TC_PLATE_OR_BUCKET(thickness)).positive()
      .check([](const Scene& s) {
        if (const BucketShape* b = s.tool.shape.bucket()) {
          if (!(b->width > 2.0 * b->thickness))
            throw SceneError("tool.shape.thickness", "a bucket's walls leave no cavity: width must exceed twice the thickness");
          if (!(b->length > b->thickness))
            throw SceneError("tool.shape.thickness", "a bucket's back wall leaves no cavity: length must exceed the thickness");
        }
      })
      .when("tool.shape.type", {"plate", "bucket"})
      .desc("Plate thickness behind the cutting face (local -z); a bucket's plates, every one. A "
            "bucket needs width > 2 thickness and length > thickness.");
  add("tool.shape.height", Kind::Number).unit("m").field(TC_SHAPE(BucketShape, height)).positive()
      .when("tool.shape.type", {"bucket"})
      .desc("Bucket: height of the back and side walls above the floor's inner face (local z).");
  add("tool.shape.min", Kind::Vec3).unit("m").field(TC_SHAPE(BoxShape, min))
      .when("tool.shape.type", {"box"}).desc("Box: local lower corner.");
  add("tool.shape.max", Kind::Vec3).unit("m").field(TC_SHAPE(BoxShape, max))
      .check([](const Scene& s) {
        const BoxShape& b = std::get<BoxShape>(s.tool.shape.shape);
        for (int a = 0; a < 3; ++a) {
          if (!(b.max[a] > b.min[a])) notGreater("tool.shape.max", a, " must exceed tool.shape.min's");
        }
      })
      .when("tool.shape.type", {"box"})
      .desc("Box: local upper corner, every component greater than min's.");
  add("tool.shape.path", Kind::Path).required().asset(TC_SHAPE(MeshShape, path)).when("tool.shape.type", {"mesh"})
      .desc("OBJ file (local coordinates), relative to the scene file's directory.");

  add("tool.pose", Kind::Object)
      .bind(nullptr,
            [](Scene& s, const json& v, const std::string&) {
              s.tool.pose = scene_values::readPose(v, PoseConfig{}, "tool.pose");
            })
      .desc(
      "Pose of the tool at t = 0: world position of the local origin and the world directions "
      "of local +z (normal) and +x (width_axis), or rpy_deg, or quat.");
  addPoseKeys(t, "tool.pose", false);

}

void motionKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  add("tool.motion", Kind::Object).desc("How the tool moves (a kinematic script, or dynamic).");
  add("tool.motion.type", Kind::Enum).choice(TC_MEMBER(tool.motion.type), kMotionNames)
      .desc("`linear`: constant velocity and angular velocity; `keyframes`: poses at times, "
            "position lerp and rotation slerp between them, held before the first and after "
            "the last; `joints`: a chain of revolute joints with rate schedules (excavator "
            "boom and bucket); `dynamic`: a rigid body driven by a force against the soil "
            "failure constraint (docs/model.md section 8).");
  add("tool.motion.velocity", Kind::Vec3).unit("m/s").field(TC_MEMBER(tool.motion.velocity))
      .when("tool.motion.type", {"linear"}).desc("Velocity of the tool origin (world).");
  add("tool.motion.angular_velocity", Kind::Vec3).unit("rad/s").field(TC_MEMBER(tool.motion.angular_velocity))
      .range(-1e4, 1e4)
      .when("tool.motion.type", {"linear"})
      .desc("Angular velocity (world) about the moving tool origin.");
  add("tool.motion.keyframes", Kind::ObjectArray).required().minItems(1)
      .bind([](const Scene& s) { return scene_values::writeKeyframes(s.tool.motion.keyframes); },
            [](Scene& s, const json& v, const std::string&) {
              s.tool.motion.keyframes = scene_values::readKeyframes(v, s.tool.pose);
            })
      .when("tool.motion.type", {"keyframes"})
      .desc("Poses at times, t strictly increasing; the pose at t is interpolated between the "
            "surrounding keyframes (velocity and angular velocity constant per segment), the "
            "first keyframe's pose before its t, the last's after. Absent keys of a "
            "keyframe's pose are taken from tool.pose.");
  add("tool.motion.keyframes[].t", Kind::Number).unit("s").required().desc("Keyframe time.");
  add("tool.motion.keyframes[].pose", Kind::Object).text("tool.pose")
      .desc("Pose at that time; same keys as tool.pose.");
  addPoseKeys(t, "tool.motion.keyframes[].pose", true);
  add("tool.motion.joints", Kind::ObjectArray).required().minItems(1)
      .bind([](const Scene& s) { return scene_values::writeJoints(s.tool.motion.joints); },
            [](Scene& s, const json& v, const std::string&) {
              s.tool.motion.joints = scene_values::readJoints(v);
            })
      .when("tool.motion.type", {"joints"})
      .desc("Chain of revolute joints, base first; the tool is fixed to the last. Pivots and "
            "axes are given in the world at t = 0 (where tool.pose places the tool). Joint 0 "
            "is the base: rotating it moves joints 1..n-1 and the tool; joint j moves only "
            "the joints after it. The tool pose at t is R_0(theta_0) ... R_{n-1}(theta_{n-1}) "
            "applied to tool.pose, R_j the rotation about joint j's t = 0 axis through its "
            "t = 0 pivot (product of exponentials).");
  add("tool.motion.joints[].pivot", Kind::Vec3).unit("m").required()
      .desc("A point of the joint axis, world at t = 0.");
  add("tool.motion.joints[].axis", Kind::Vec3).def(arr(JointConfig{}.axis))
      .desc("Joint axis direction, world at t = 0 (normalised); positive rates turn "
            "counter-clockwise about it (right-hand rule).");
  add("tool.motion.joints[].rates", Kind::ObjectArray).required().minItems(1)
      .desc("Piecewise-constant rate schedule, t strictly increasing: each rate applies from "
            "its t until the next entry's t; the last one holds for ever (end with rate 0 to "
            "stop); the rate is 0 before the first t. The joint angle is the exact integral.");
  add("tool.motion.joints[].rates[].t", Kind::Number).unit("s").required()
      .desc("Time from which this rate applies.");
  add("tool.motion.joints[].rates[].rate_deg_s", Kind::Number).unit("deg/s").required()
      .desc("Joint rate.");
  add("tool.motion.mass", Kind::Number).unit("kg").field(TC_MEMBER(tool.motion.mass)).range(1e-20, kInf, false, true)
      .when("tool.motion.type", {"dynamic"})
      .desc("Mass of the dynamic tool body. At least 1e-20 kg: Bullet holds the mass, its inverse "
            "and the inertia in single precision (a tool of 1e-46 kg became massless, a static "
            "body that never moved, and one of 1e-40 kg moved NaN m).");
  add("tool.motion.drive_force", Kind::Vec3).unit("N").field(TC_MEMBER(tool.motion.drive_force))
      .when("tool.motion.type", {"dynamic"})
      .desc("Constant driving force (world) applied at the tool's centre of mass; the soil "
            "failure constraint resists it up to the FEE force (docs/model.md section 8).");
  add("tool.motion.drive_torque", Kind::Vec3).unit("N m").field(TC_MEMBER(tool.motion.drive_torque))
      .when("tool.motion.type", {"dynamic"})
      .desc("Constant driving torque (world) about the tool's centre of mass.");
  add("tool.motion.hold_weight", Kind::Boolean).field(TC_MEMBER(tool.motion.hold_weight))
      .when("tool.motion.type", {"dynamic"})
      .desc("The machine carries the tool's weight (no gravity on the tool body).");
  add("tool.motion.lock_rotation", Kind::Boolean).field(TC_MEMBER(tool.motion.lock_rotation))
      .when("tool.motion.type", {"dynamic"})
      .desc("The machine holds the tool's orientation (only translation is free).");
}

void cuttingKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- cutting ----
  add("cutting", Kind::Object).desc("Slicing, slope estimation and FEE forces.");
  add("cutting.enabled", Kind::Boolean).field(TC_MEMBER(cutting.enabled)).desc("Compute FEE forces.");
  add("cutting.slice_width", Kind::Number).unit("m").field(TC_MEMBER(cutting.slice_width)).positive()
      .desc("Slice width w_s: spacing of the slicing planes across the submerged width.");
  add("cutting.slope_window", Kind::Enum).choice(TC_MEMBER(cutting.slope_window), kSlopeWindowNames)
      .desc("Window of the slope estimation per slice: \"wedge\" marches the slice's wedge reach "
            "(from its previous step, the larger of the FEE's wedge and the velocity decomposition's, "
            "at most twice its march; first step: the static wedge on "
            "flat ground at the tool depth) plus cutting.slope_margin, weights decaying over cutting.slope_decay_fraction of the "
            "reach, and only samples above that wedge's base (its failure line from the tip, within the margin) counted; "
            "\"fixed\" marches cutting.slope_march with decay cutting.slope_decay "
            "(docs/slope_estimation.md).");
  add("cutting.slope_margin", Kind::Number).unit("dx").field(TC_MEMBER(cutting.slope_margin)).range(0.0, 100.0)
      .desc("Wedge window: how far the march goes beyond the wedge's front, and the samples below its "
            "base, in grid cells along the slope line (from the tool plane: times sin rho, at least one "
            "cell); the weights fade linearly to 0 over it (0: a hard end).");
  add("cutting.slope_decay_fraction", Kind::Number).unit("-").field(TC_MEMBER(cutting.slope_decay_fraction))
      .range(0.0, 10.0, true)
      .desc("Wedge window: decay length of the weights as a fraction of the wedge's reach "
            "from the tool plane (at least one cell).");
  add("cutting.slope_decay", Kind::Number).unit("m").field(TC_MEMBER(cutting.slope_decay)).positive()
      .desc("Fixed window: length over which the weights of the slope-line fit decay "
            "exponentially with distance to the tool.");
  add("cutting.slope_march", Kind::Number).unit("m").field(TC_MEMBER(cutting.slope_march)).positive()
      .desc("Fixed window: how far the surface march of the slope estimation may go from the "
            "tool (at most 6 decay lengths). Also how far a buried tool probes up for the "
            "surface.");
  add("cutting.log_slices", Kind::Boolean).field(TC_MEMBER(cutting.log_slices))
      .desc("Write per-slice records into forces.json.");
  add("cutting.velocity_beta", Kind::Enum).choice(TC_MEMBER(cutting.velocity_beta), kVelocityBetaNames)
      .desc("Failure angle used to decompose the slice velocity on (i_w, i_b) for Eq. 3: the "
            "static wedge's (delta' = delta), the slice's previous one, or beta and delta' "
            "iterated to a fixed point (docs/wedge_physics.md).");
}

void particleKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- particles ----
  add("particles", Kind::Object).desc("Soil particles (docs/model.md section 6).");
  add("particles.enabled", Kind::Boolean).field(TC_MEMBER(particles.enabled))
      .desc("Spawn rigid-body particles from removed soil and measure the surcharge.");
  add("particles.radius", Kind::Number).unit("m").field(TC_MEMBER(particles.radius)).range(1e-3, 1e12)
      .desc("Particle radius. At least 1 mm: Bullet's contact solver overflows for spheres of "
            "micrometres (one of 1e-9 m weighs 7.5e-24 kg; its velocity became inf).");
  add("particles.density", Kind::Number).unit("kg/m^3").field(TC_MEMBER(particles.density)).nonNegative()
      .derived("soil.gamma / |gravity|",
               [](Scene& s) { s.particles.density = s.soil.gamma / s.gravity.norm(); })
      .desc("Particle density. The default makes a particle weigh what the soil it came from "
            "weighed; summary.json lists both when a scene sets them apart. Above 0 when particles "
            "are enabled (a particle needs a mass); 0, the default of weightless soil "
            "(soil.gamma = 0), only without particles.");
  add("particles.max_count", Kind::Integer).field(TC_MEMBER(particles.max_count)).range(0, 10000000)
      .desc("Most particles alive at once; removed soil beyond it stays in the budget as "
            "unspawned volume.");
  add("particles.friction", Kind::Number).field(TC_MEMBER(particles.friction)).nonNegative()
      .desc("Coulomb friction coefficient of particle contacts.");
  add("particles.rest_speed", Kind::Number).unit("m/s").field(TC_MEMBER(particles.rest_speed)).nonNegative()
      .desc("A particle slower than this (relative to the tool, in a bucket's cavity) ...");
  add("particles.rest_time", Kind::Number).unit("s").field(TC_MEMBER(particles.rest_time)).nonNegative()
      .desc("... for this long, touching terrain and not the tool, merges back into the soil; in a "
            "bucket's cavity, touching the bucket (or the soil it carries) and not the terrain, it "
            "is carried (docs/model.md section 6).");
  add("particles.rolling_friction", Kind::Number).unit("m").field(TC_MEMBER(particles.rolling_friction)).nonNegative()
      .desc("Rolling-resistance lever arm of each contact pair; with friction and radius it sets the steepest face a particle rests on, atan(min(friction, rolling_friction / radius)), which is also the turn after which a bucket releases the soil it carries (docs/model.md section 6).");
  add("particles.surcharge_tau", Kind::Number).unit("s").field(TC_MEMBER(particles.surcharge_tau)).nonNegative()
      .desc("Time constant of the impulse-conserving exponential average of the surcharge "
            "load (0: unfiltered); docs/wedge_physics.md.");
  add("particles.spawn_gap", Kind::Number).unit("m").field(TC_MEMBER(particles.spawn_gap)).nonNegative()
      .desc("Clearance of a new particle from the tool, the soil and other particles.");
  add("particles.spawn_layers", Kind::Integer).field(TC_MEMBER(particles.spawn_layers)).range(1, 1000)
      .desc("Layers of spawn spots stacked above a wedge.");
  add("particles.solver_iterations", Kind::Integer).field(TC_MEMBER(particles.solver_iterations)).range(1, 1000)
      .desc("Bullet sequential-impulse solver iterations per step.");
  add("particles.substeps", Kind::Integer).field(TC_MEMBER(particles.substeps)).range(1, 1000)
      .desc("Bullet steps of dt / substeps per simulation step (forces are averaged over dt).");
}

void renderKeys(std::vector<Key>& t) {
  auto add = [&t](const std::string& path, Kind kind) { return appendRow(t, path, kind); };
  // ---- render ----
  add("render", Kind::Object).desc("PNG frames (docs/model.md section 7).");
  add("render.enabled", Kind::Boolean).field(TC_MEMBER(render.enabled)).desc("Render frames.");
  add("render.width", Kind::Integer).unit("px").field(TC_MEMBER(render.width)).range(1, 4096)
      .desc("Image width (width x height at most 4096 x 4096).");
  add("render.height", Kind::Integer).unit("px").field(TC_MEMBER(render.height)).range(1, 4096).desc("Image height.");
  add("render.every", Kind::Integer).field(TC_MEMBER(render.every)).range(1, 1e9).desc("Render one frame every N steps.");
  add("render.slope_lines", Kind::Boolean).field(TC_MEMBER(render.slope_lines)).desc("Draw the white slope-line overlay.");
  add("render.ground_grid", Kind::Boolean).field(TC_MEMBER(render.ground_grid)).desc("Draw a reference grid on the ground.");
  add("render.camera", Kind::Object).desc("Perspective camera.");
  add("render.camera.eye", Kind::Vec3).unit("m").field(TC_MEMBER(render.camera.eye)).desc("Camera position.");
  add("render.camera.target", Kind::Vec3).unit("m").field(TC_MEMBER(render.camera.target))
      .desc("Point looked at; differs from eye.");
  add("render.camera.up", Kind::Vec3).field(TC_MEMBER(render.camera.up))
      .check([](const Scene& s) {
        const CameraConfig& c = s.render.camera;
        const Vec3 view = c.target - c.eye;
        if (!(view.norm() > 1e-9)) throw SceneError("render.camera.target", "must differ from render.camera.eye");
        if (!(view.cross(c.up).norm() > 1e-6 * view.norm() * c.up.norm())) {
          throw SceneError("render.camera.up", "is zero or parallel to the viewing direction");
        }
        // Only for a scene that renders: a grid moved far from the world origin leaves the
        // default camera there, which a run without frames never uses.
        if (!s.render.enabled) return;
        // The renderer takes the camera in single precision, relative to the grid's float origin
        // (SparseGrid::floatOrigin, as the frame writer passes it), and refuses it by
        // cameraFault (render/render_config.h), asked here too: an eye and a target closer than a float's resolution at
        // their coordinates ([2, 0, 0.5] and [2.0000001, 0, 0.5]) passed the test above and the
        // run failed with "render: degenerate camera", naming no key.
        const Vec3 o = SparseGrid::floatOrigin(s.grid.min);
        const CameraFault fault =
            cameraFault((c.eye - o).cast<float>(), (c.target - o).cast<float>(), c.up.cast<float>());
        if (fault == CameraFault::SamePoint) {
          throw SceneError("render.camera.target",
                           "is the same point as render.camera.eye in single precision, which the renderer "
                           "uses (float resolution at these coordinates); move them further apart");
        }
        if (fault == CameraFault::Up) {
          throw SceneError("render.camera.up",
                           "is zero or parallel to the viewing direction in single precision, which the "
                           "renderer uses");
        }
      })
      .desc("Up direction; not parallel to target - eye.");
  add("render.camera.fov_deg", Kind::Number).unit("deg").field(TC_MEMBER(render.camera.fov_deg)).range(0.01, 179.0, false, false)
      .desc("Vertical field of view (the renderer's projection takes it as a float: 179.9999999 "
            "rounded to 180).");
}

std::vector<Key> build() {
  std::vector<Key> t;
  topLevelKeys(t);
  gridKeys(t);
  terrainKeys(t);
  soilKeys(t);
  toolKeys(t);
  motionKeys(t);
  cuttingKeys(t);
  particleKeys(t);
  renderKeys(t);
  fillBoundDefaults(t);
  return t;
}

}  // namespace

const std::vector<Key>& keys() {
  static const std::vector<Key> table = build();
  return table;
}

}  // namespace terracut::schema
