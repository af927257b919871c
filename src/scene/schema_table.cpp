// The table of scene keys (SPEC sections 4 and 10). Each entry: path, JSON kind, unit,
// default, allowed range / values, the type it belongs to, and its meaning. Defaults here are
// what the loader fills in; tests/scene/test_scene.cpp checks that they agree with the
// default member initialisers of scene/scene.h and cutting/fee.h.
#include <limits>

#include "scene/schema.h"

namespace terracut::schema {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Fluent editing of the entry just appended, so that each key reads as one sentence.
class Def {
 public:
  explicit Def(Key& k) : k_(k) {}
  Def& unit(const std::string& u) { k_.unit = u; return *this; }
  Def& def(const nlohmann::json& v) { k_.default_value = v; return *this; }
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

 private:
  Key& k_;
};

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
  auto vecDefault = [&](Def d, const char* name, const nlohmann::json& v) {
    if (keyframe) {
      d.text(std::string("tool.pose.") + name);
    } else {
      d.def(v);
    }
  };
  vecDefault(add("position", Kind::Vec3).unit("m").desc(
                 "World position of the tool origin (the centre of the cutting edge)." + inherit),
             "position", {0.0, 0.0, -0.5});
  vecDefault(add("normal", Kind::Vec3).desc(
                 "World direction of the tool's front normal (local +z, out of the cutting "
                 "face). Must not be zero." + inherit),
             "normal", {0.866, 0.0, 0.5});
  vecDefault(add("width_axis", Kind::Vec3).desc(
                 "World direction of the tool's width (local +x); re-orthogonalised against "
                 "`normal`. Must not be parallel to it." + inherit),
             "width_axis", {0.0, 1.0, 0.0});
  add("rpy_deg", Kind::Vec3).unit("deg").text("none").desc(
      "Alternative to normal/width_axis: roll, pitch, yaw of the tool frame, "
      "R = Rz(yaw) Ry(pitch) Rx(roll) (local to world); [0, 0, 0] puts the width along world x "
      "and the normal along world z. Not together with normal, width_axis or quat.");
  add("quat", Kind::Vec4).text("none").desc(
      "Alternative to normal/width_axis: quaternion [w, x, y, z] of the tool frame (local to "
      "world), normalised when not unit. Not together with normal, width_axis or rpy_deg.");
}

std::vector<Key> build() {
  std::vector<Key> t;
  auto add = [&t](const std::string& path, Kind kind) {
    t.push_back(Key{});
    t.back().path = path;
    t.back().kind = kind;
    return Def(t.back());
  };

  // ---- top level ----
  add("name", Kind::String).def("scene").desc("Name of the scene, copied into the logs.");
  add("description", Kind::String).def("").desc("Free text: what the scene is for.");
  add("dt", Kind::Number).unit("s").def(0.01).positive().desc("Time step.");
  add("duration", Kind::Number).unit("s").def(1.0).positive().desc(
      "Simulated time; the run takes ceil(duration / dt) steps.");
  add("gravity", Kind::Vec3).unit("m/s^2").def({0.0, 0.0, -9.81}).desc(
      "Gravity vector (world frame, z up). Must not be zero.");

  // ---- grid ----
  add("grid", Kind::Object).desc("The level set grid.");
  add("grid.dx", Kind::Number).unit("m").def(0.05).positive().desc(
      "Grid spacing; the signed distance band is clamped to [-dx, dx].");
  add("grid.min", Kind::Vec3).unit("m").def({-2.0, -4.0, -2.0}).desc(
      "Lower corner of the simulated region (world).");
  add("grid.max", Kind::Vec3).unit("m").def({8.0, 4.0, 1.0}).desc(
      "Upper corner of the simulated region; every component greater than grid.min's.");
  add("grid.volume", Kind::Enum).def("centered").choices({"paper", "centered"}).desc(
      "Per-vertex volume estimator: `paper` is Eq. 4 (V = -f/dx dx^3 where f < 0, under-counts "
      "about half a cell per unit of surface area); `centered` the unbiased cell fraction "
      "clamp(1/2 - f/dx, 0, 1) dx^3.");

  // ---- terrain ----
  add("terrain", Kind::Object).desc("Initial soil surface.");
  add("terrain.type", Kind::Enum).def("plane").choices({"plane", "dome", "heightmap", "mesh"})
      .desc("`plane`: soil below z = height; `dome`: the plane plus a spherical cap; "
            "`heightmap`: soil below a grey-level image; `mesh`: soil inside an OBJ mesh "
            "(signed distance by Baerentzen & Aanaes 2002).");
  add("terrain.height", Kind::Number).unit("m").def(0.0).when("terrain.type", {"plane", "dome"})
      .desc("Height of the ground plane.");
  add("terrain.center", Kind::Vec2).unit("m").def({0.0, 0.0}).when("terrain.type", {"dome"})
      .desc("Dome centre (x, y) on the plane.");
  add("terrain.radius", Kind::Number).unit("m").def(2.0).positive()
      .when("terrain.type", {"dome"}).desc("Base radius of the spherical cap.");
  add("terrain.dome_height", Kind::Number).unit("m").def(1.0).positive()
      .when("terrain.type", {"dome"}).desc("Height of the cap above the plane.");
  add("terrain.path", Kind::Path).required().when("terrain.type", {"heightmap", "mesh"})
      .desc("Heightmap image (PNG/PGM) or OBJ mesh, relative to the scene file's directory.");
  add("terrain.size", Kind::Vec2).unit("m").def({10.0, 10.0}).positive()
      .when("terrain.type", {"heightmap"})
      .desc("Extent of the heightmap: it covers [0, sx] x [0, sy] in world x, y.");
  add("terrain.height_range", Kind::Vec2).unit("m").def({0.0, 1.0})
      .when("terrain.type", {"heightmap"})
      .desc("Grey level 0 maps to z0, full white to z1 (bilinear between pixels).");

  // ---- soil (SPEC section 4) ----
  add("soil", Kind::Object).desc("Soil strength and FEE model parameters (SPEC section 4).");
  add("soil.gamma", Kind::Number).unit("N/m^3").def(17658.0).nonNegative()
      .desc("Specific weight gamma (density times g).");
  add("soil.phi_deg", Kind::Number).unit("deg").def(35.0).range(0.0, 89.0)
      .desc("Internal friction angle phi.");
  add("soil.c", Kind::Number).unit("Pa").def(0.0).nonNegative().desc("Cohesion c.");
  add("soil.delta_deg", Kind::Number).unit("deg").def(20.0).range(0.0, 89.0)
      .desc("Tool/soil friction angle delta (before the velocity effect of Eq. 3).");
  add("soil.ca", Kind::Number).unit("Pa").def(0.0).nonNegative()
      .desc("Tool/soil adhesion c_a (before the velocity effect of Eq. 3).");
  add("soil.c1", Kind::Number).unit("s/m").def(100.0).nonNegative()
      .desc("Velocity smoothing c_1 of Eq. 3: delta' = tanh(-c1 v_bw) delta.");
  add("soil.k_sing", Kind::Number).unit("N/m").def(1.0e6).positive()
      .desc("Singular resistance per unit width at the nominal depth: the cap "
            "F_sing = k_sing d / nominal_depth used near singular wedges.");
  add("soil.nominal_depth", Kind::Number).unit("m").def(1.0).positive()
      .desc("Depth at which the singular resistance equals k_sing.");

  // ---- tool ----
  add("tool", Kind::Object).desc("The cutting tool: shape, initial pose, motion.");
  add("tool.shape", Kind::Object).desc(
      "Tool geometry in its local frame: origin at the centre of the cutting edge, +x along "
      "the width, +y from the edge up the tool, +z the front normal (+y = +z x +x).");
  add("tool.shape.type", Kind::Enum).def("plate").choices({"plate", "box", "mesh"}).desc(
      "`plate`: the box x in [-width/2, width/2], y in [0, length], z in [-thickness, 0] (front "
      "face = cutting face); `box`: an axis-aligned local box; `mesh`: a closed OBJ mesh in "
      "local coordinates.");
  add("tool.shape.width", Kind::Number).unit("m").def(5.0).positive()
      .when("tool.shape.type", {"plate"}).desc("Plate width (local x).");
  add("tool.shape.length", Kind::Number).unit("m").def(2.5).positive()
      .when("tool.shape.type", {"plate"}).desc("Plate length from the cutting edge up (local y).");
  add("tool.shape.thickness", Kind::Number).unit("m").def(0.05).positive()
      .when("tool.shape.type", {"plate"}).desc("Plate thickness behind the cutting face (local -z).");
  add("tool.shape.min", Kind::Vec3).unit("m").def({-2.5, 0.0, -0.05})
      .when("tool.shape.type", {"box"}).desc("Box: local lower corner.");
  add("tool.shape.max", Kind::Vec3).unit("m").def({2.5, 2.5, 0.0})
      .when("tool.shape.type", {"box"})
      .desc("Box: local upper corner, every component greater than min's.");
  add("tool.shape.path", Kind::Path).required().when("tool.shape.type", {"mesh"})
      .desc("OBJ file (local coordinates), relative to the scene file's directory.");

  add("tool.pose", Kind::Object).desc(
      "Pose of the tool at t = 0: world position of the local origin and the world directions "
      "of local +z (normal) and +x (width_axis), or rpy_deg, or quat.");
  addPoseKeys(t, "tool.pose", false);

  add("tool.motion", Kind::Object).desc("How the tool moves (a kinematic script, or dynamic).");
  add("tool.motion.type", Kind::Enum).def("linear")
      .choices({"linear", "keyframes", "joints", "dynamic"})
      .desc("`linear`: constant velocity and angular velocity; `keyframes`: poses at times, "
            "position lerp and rotation slerp between them, held before the first and after "
            "the last; `joints`: a chain of revolute joints with rate schedules (excavator "
            "boom and bucket); `dynamic`: a rigid body driven by a force against the soil "
            "failure constraint (SPEC section 8).");
  add("tool.motion.velocity", Kind::Vec3).unit("m/s").def({1.0, 0.0, 0.0})
      .when("tool.motion.type", {"linear"}).desc("Velocity of the tool origin (world).");
  add("tool.motion.angular_velocity", Kind::Vec3).unit("rad/s").def({0.0, 0.0, 0.0})
      .range(-1e4, 1e4)
      .when("tool.motion.type", {"linear"})
      .desc("Angular velocity (world) about the moving tool origin.");
  add("tool.motion.keyframes", Kind::ObjectArray).required().minItems(1)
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
      .when("tool.motion.type", {"joints"})
      .desc("Chain of revolute joints, base first; the tool is fixed to the last. Pivots and "
            "axes are given in the world at t = 0 (where tool.pose places the tool). Joint 0 "
            "is the base: rotating it moves joints 1..n-1 and the tool; joint j moves only "
            "the joints after it. The tool pose at t is R_0(theta_0) ... R_{n-1}(theta_{n-1}) "
            "applied to tool.pose, R_j the rotation about joint j's t = 0 axis through its "
            "t = 0 pivot (product of exponentials).");
  add("tool.motion.joints[].pivot", Kind::Vec3).unit("m").required()
      .desc("A point of the joint axis, world at t = 0.");
  add("tool.motion.joints[].axis", Kind::Vec3).def({0.0, 1.0, 0.0})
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
  add("tool.motion.mass", Kind::Number).unit("kg").def(2000.0).positive()
      .when("tool.motion.type", {"dynamic"}).desc("Mass of the dynamic tool body.");
  add("tool.motion.drive_force", Kind::Vec3).unit("N").def({1.0e5, 0.0, 0.0})
      .when("tool.motion.type", {"dynamic"})
      .desc("Constant driving force (world) applied at the tool's centre of mass; the soil "
            "failure constraint resists it up to the FEE force (SPEC section 8).");
  add("tool.motion.drive_torque", Kind::Vec3).unit("N m").def({0.0, 0.0, 0.0})
      .when("tool.motion.type", {"dynamic"})
      .desc("Constant driving torque (world) about the tool's centre of mass.");
  add("tool.motion.hold_weight", Kind::Boolean).def(true)
      .when("tool.motion.type", {"dynamic"})
      .desc("The machine carries the tool's weight (no gravity on the tool body).");
  add("tool.motion.lock_rotation", Kind::Boolean).def(true)
      .when("tool.motion.type", {"dynamic"})
      .desc("The machine holds the tool's orientation (only translation is free).");

  // ---- cutting ----
  add("cutting", Kind::Object).desc("Slicing, slope estimation and FEE forces.");
  add("cutting.enabled", Kind::Boolean).def(true).desc("Compute FEE forces.");
  add("cutting.slice_width", Kind::Number).unit("m").def(0.1).positive()
      .desc("Slice width w_s: spacing of the slicing planes across the submerged width.");
  add("cutting.slope_decay", Kind::Number).unit("m").def(0.5).positive()
      .desc("Length over which the weights of the slope-line fit decay exponentially with "
            "distance to the tool.");
  add("cutting.slope_march", Kind::Number).unit("m").def(3.0).positive()
      .desc("How far the surface march of the slope estimation may go from the tool.");
  add("cutting.log_slices", Kind::Boolean).def(false)
      .desc("Write per-slice records into forces.json.");

  // ---- particles ----
  add("particles", Kind::Object).desc("Soil particles (SPEC section 6).");
  add("particles.enabled", Kind::Boolean).def(false)
      .desc("Spawn rigid-body particles from removed soil and measure the surcharge.");
  add("particles.radius", Kind::Number).unit("m").def(0.1).positive().desc("Particle radius.");
  add("particles.density", Kind::Number).unit("kg/m^3").def(1800.0).positive()
      .desc("Particle density.");
  add("particles.max_count", Kind::Integer).def(5000).range(0, 10000000)
      .desc("Most particles alive at once; removed soil beyond it stays in the budget as "
            "unspawned volume.");
  add("particles.friction", Kind::Number).def(0.6).nonNegative()
      .desc("Coulomb friction coefficient of particle contacts.");
  add("particles.rest_speed", Kind::Number).unit("m/s").def(0.05).nonNegative()
      .desc("A particle slower than this ...");
  add("particles.rest_time", Kind::Number).unit("s").def(0.5).nonNegative()
      .desc("... for this long, touching terrain and not the tool, merges back into the soil.");
  add("particles.rolling_friction", Kind::Number).unit("m").def(0.02).nonNegative()
      .desc("Rolling-resistance lever arm of each contact pair.");
  add("particles.spawn_gap", Kind::Number).unit("m").def(0.01).nonNegative()
      .desc("Clearance of a new particle from the tool, the soil and other particles.");
  add("particles.spawn_layers", Kind::Integer).def(4).range(1, 1000)
      .desc("Layers of spawn spots stacked above a wedge.");
  add("particles.solver_iterations", Kind::Integer).def(10).range(1, 1000)
      .desc("Bullet sequential-impulse solver iterations per step.");
  add("particles.substeps", Kind::Integer).def(1).range(1, 1000)
      .desc("Bullet steps of dt / substeps per simulation step (forces are averaged over dt).");

  // ---- render ----
  add("render", Kind::Object).desc("PNG frames (SPEC section 7).");
  add("render.enabled", Kind::Boolean).def(false).desc("Render frames.");
  add("render.width", Kind::Integer).unit("px").def(1280).range(1, 4096)
      .desc("Image width (width x height at most 4096 x 4096).");
  add("render.height", Kind::Integer).unit("px").def(720).range(1, 4096).desc("Image height.");
  add("render.every", Kind::Integer).def(5).range(1, 1e9).desc("Render one frame every N steps.");
  add("render.slope_lines", Kind::Boolean).def(true).desc("Draw the white slope-line overlay.");
  add("render.ground_grid", Kind::Boolean).def(true).desc("Draw a reference grid on the ground.");
  add("render.camera", Kind::Object).desc("Perspective camera.");
  add("render.camera.eye", Kind::Vec3).unit("m").def({-6.0, -8.0, 5.0}).desc("Camera position.");
  add("render.camera.target", Kind::Vec3).unit("m").def({2.0, 0.0, 0.0})
      .desc("Point looked at; differs from eye.");
  add("render.camera.up", Kind::Vec3).def({0.0, 0.0, 1.0})
      .desc("Up direction; not parallel to target - eye.");
  add("render.camera.fov_deg", Kind::Number).unit("deg").def(45.0).range(0.0, 180.0, true, true)
      .desc("Vertical field of view.");
  return t;
}

}  // namespace

const std::vector<Key>& keys() {
  static const std::vector<Key> table = build();
  return table;
}

}  // namespace terracut::schema
