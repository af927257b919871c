// The soil failure constraint of a dynamic tool (docs/model.md section 8; sim/dynamic_tool.h): a
// plate driven by a constant force halts when the drive is below the FEE resistance of its
// cut, accelerates with (drive - resistance) / mass when above, and accelerates freely out
// of the soil.
#include <doctest/doctest.h>

#include <cmath>
#include <memory>

#include "core/error.h"
#include "cutting/fee.h"
#include "levelset/tool_shape.h"
#include "scene/scene.h"
#include "sim/dynamic_tool.h"
#include "sim/simulation.h"
#include "sim_helpers.h"

using namespace terracut;
using namespace terracut::simtest;
using nlohmann::json;

namespace {

constexpr double kMass = 100.0;  ///< [kg]
constexpr double kDt = 0.01;     ///< [s]

/// The tiny plate cut with a dynamic tool of 100 kg pushed along +x (default hold_weight and
/// lock_rotation: the machine carries the weight and holds the orientation).
json dynamicScene(double drive_x, double duration) {
  json doc = tinyCutScene();
  doc["dt"] = kDt;
  doc["duration"] = duration;
  doc["tool"]["motion"] = {{"type", "dynamic"}, {"mass", kMass}, {"drive_force", json::array({drive_x, 0, 0})}};
  return doc;
}

/// Horizontal FEE resistance [N] of the 1 m plate at rho 60 deg, 0.3 m deep in flat ground,
/// moving forward (v_bw . i_b < 0 and c1 = 100 s/m saturate Eq. 3: delta' = delta):
/// width * (-F_h per unit width) from the 2D model.
double analyticResistance(const SoilParams& soil) {
  WedgeInput in;
  in.alpha = 0.0;
  in.rho = M_PI / 3.0;
  in.depth = 0.3;
  const FeeResult r = solveFee(soil, in, -1.0);
  REQUIRE(r.active);
  REQUIRE_FALSE(r.singular);
  return -1.0 * toolForcePerWidth(r, in).x();
}

struct Track {
  std::vector<Vec3> position, velocity, resistance, angular_velocity;
  std::vector<double> rho, depth, alpha;  ///< logged means of the step's cut [rad], [m], [rad]
  std::vector<int> active;                ///< active slices of the step
  std::vector<bool> halted;
};

Track runDynamic(const json& doc) {
  const Scene scene = loadSceneJson(doc, TERRACUT_TEST_DATA);
  Simulation sim(scene);
  REQUIRE(sim.dynamicTool() != nullptr);
  Track t;
  t.position.push_back(sim.toolState().pose.position);
  t.velocity.push_back(sim.toolState().velocity);
  t.resistance.push_back(Vec3::Zero());
  t.angular_velocity.push_back(sim.toolState().angular_velocity);
  t.rho.push_back(0.0);
  t.depth.push_back(0.0);
  t.alpha.push_back(0.0);
  t.active.push_back(0);
  t.halted.push_back(true);
  while (!sim.done()) {
    sim.step();
    t.position.push_back(sim.toolState().pose.position);
    t.velocity.push_back(sim.toolState().velocity);
    t.resistance.push_back(sim.cutting().force);
    t.angular_velocity.push_back(sim.toolState().angular_velocity);
    t.rho.push_back(sim.cutting().rho_mean);
    t.depth.push_back(sim.cutting().depth_mean);
    t.alpha.push_back(sim.cutting().alpha_mean);
    t.active.push_back(sim.cutting().slices_active);
    t.halted.push_back(sim.dynamicTool()->halted());
  }
  return t;
}

}  // namespace

TEST_CASE("dynamic tool: a drive well below the FEE resistance halts the plate") {
  const SoilParams soil = loadSceneJson(tinyCutScene(), TERRACUT_TEST_DATA).soil;
  const double R = analyticResistance(soil);
  MESSAGE("analytic horizontal resistance of the 1 m plate at 0.3 m: " << R << " N");
  REQUIRE(R > 1000.0);
  // A quarter of the resistance: along the tool's normal the drive has 0.866 D = 0.22 R,
  // against the normal bound |F . n| ~ 0.95 R; along the blade 0.5 D = 0.125 R against
  // |F . i_b| ~ 0.33 R (delta = 20 deg): both well inside the bounds.
  const double drive = 0.25 * R;
  const Track t = runDynamic(dynamicScene(drive, 0.5));
  const size_t n = t.position.size();
  REQUIRE(n == 51);
  // The first step meets the bound of the initial placement; it moves at most
  // drive / mass * dt^2 = 0.7 mm (the one-step latency's bound, before 2026-12-25 when the
  // first step was free). After a transient of 3 steps the tool stands still.
  const Vec3 settled = t.position[3];
  CHECK((settled - t.position[0]).norm() < 2.0 * drive / kMass * kDt * kDt);
  double max_speed = 0.0, max_wander = 0.0;
  int halted = 0;
  for (size_t k = 3; k < n; ++k) {
    max_speed = std::max(max_speed, t.velocity[k].norm());
    max_wander = std::max(max_wander, (t.position[k] - settled).norm());
    halted += t.halted[k] ? 1 : 0;
  }
  MESSAGE("halting: drive " << drive << " N; after step 3: max speed " << max_speed
          << " m/s, max distance from the step-3 pose " << max_wander << " m");
  CHECK(max_speed < 1e-3);
  CHECK(max_wander < 1e-4);
  CHECK(halted == int(n - 3));
}

TEST_CASE("dynamic tool: a heavy plate reaching a soil face slowly meets its bound at the first contact") {
  // A 10^6 kg plate driven at 2600 N (0.9 of the face's FEE bound) from rest, its edge 1 cm
  // from the vertical face of a soil block (experiments/hard/assets/vertical_face.obj, the face
  // at x = 1 m), dt 1 ms: it meets the face at 7 mm/s, 7 um per step, under 1e-3 dx (0.1 mm),
  // the move below which a halted tool's bound is kept. Before 2026-12-25 a tool that had no
  // bound yet kept the zero one at such moves, and this plate ran into the block freely
  // (10.4 mm/s at 4 s and rising); now the first step that cuts sets the bound, and the plate
  // decelerates at (|F| - D) / m.
  json doc = tinyCutScene();
  doc["dt"] = 0.001;
  doc["duration"] = 4.0;
  doc["terrain"] = {{"type", "mesh"}, {"path", "assets/vertical_face.obj"}};
  doc["tool"]["pose"]["position"] = json::array({0.99, 0.0, -0.3});
  doc["tool"]["motion"] = {{"type", "dynamic"}, {"mass", 1e6}, {"drive_force", json::array({2600.0, 0, 0})}};
  const Scene scene = loadSceneJson(doc, std::string(TERRACUT_SOURCE_DIR) + "/experiments/hard");
  Simulation sim(scene);
  long contact = -1;
  double v_contact = 0.0, bound_at_contact = 0.0;
  while (!sim.done()) {
    sim.step();
    const json& r = sim.lastRecord();
    if (contact < 0 && r["carve"]["vertices_removed"].get<long>() > 0) {
      contact = r["step"].get<long>();
      v_contact = sim.toolState().velocity.x();
      const json& b = r["dynamics"]["resistance_force"];
      bound_at_contact = Vec3(b[0].get<double>(), b[1].get<double>(), b[2].get<double>()).norm();
    }
  }
  REQUIRE(contact > 0);
  const double v_end = sim.toolState().velocity.x();
  MESSAGE("contact at step " << contact << " at " << v_contact << " m/s, bound " << bound_at_contact
                             << " N; at the end " << v_end << " m/s");
  CHECK(v_contact * scene.dt < 1e-3 * scene.grid.dx);  // the slow contact this case is about
  CHECK(bound_at_contact > 2600.0);
  CHECK(v_end < v_contact);
  CHECK(v_end > 0.0);  // 10^6 kg at (|F| - D) / m ~ 2.5e-4 m/s^2: still slowing down
}

TEST_CASE("dynamic tool: a drive well above the resistance accelerates with (drive - resistance) / mass") {
  const SoilParams soil = loadSceneJson(tinyCutScene(), TERRACUT_TEST_DATA).soil;
  const double R = analyticResistance(soil);
  const double drive = 4.0 * R;
  // 0.1 s: the plate reaches ~2.5 m/s and 0.13 m; the soil's downward pull (the force on a
  // 60 deg blade points 10 deg below horizontal) sinks it by only ~2 cm in that time.
  const Track t = runDynamic(dynamicScene(drive, 0.1));
  const size_t n = t.position.size();
  REQUIRE(n == 11);
  // Step 1 meets the bound of the initial placement (the FEE of the wedge the plate starts
  // in, 0.3 m deep at 60 deg: R within 3%, the flat-ground accuracy of the 3D model). Until
  // 2026-12-25 it had none: free acceleration drive / mass, 4/3 of this.
  CHECK(std::abs(t.velocity[1].x() - (drive - R) / kMass * kDt) <= 0.03 * R / kMass * kDt);
  // Every later step: the soil's motor along the motion (+x: the drive is along x and the
  // motor only opposes the motion) is at its bound, the magnitude of the previous step's
  // FEE force, so dv_x = (drive - |F(previous)|) / mass * dt. (Before issue 12 the bound
  // was per tool axis and the constraint applied F itself, dv_x = (drive + F_x) / m dt; the
  // one-sided motor of docs/wedge_physics.md resists with |F| along the motion instead.)
  // 1e-3: Bullet integrates in single precision.
  for (size_t k = 2; k < n; ++k) {
    INFO("step " << k);
    const double expected = (drive - t.resistance[k - 1].norm()) / kMass * kDt;
    CHECK(t.velocity[k].x() - t.velocity[k - 1].x() == doctest::Approx(expected).scale(0).epsilon(1e-3));
    CHECK(t.position[k].x() > t.position[k - 1].x());
  }
  // Against the 2D model, step by step: the resistance of each step is the 2D FEE of the
  // wedge the step logged (its mean rho, alpha and depth; forward motion saturates Eq. 3,
  // delta' = delta), times the 1 m width: 3% (the flat-ground accuracy of the 3D model).
  // The plate sinks (depth 0.30 -> ~0.32 m) and the slices see rho between 60 and 67 deg at
  // dx = 0.1, so the resistance varies by ~25% over the run: a fixed R cannot be checked
  // tighter than that, the logged wedge can.
  double r2d_sum = 0.0;
  for (size_t k = 1; k < n; ++k) {
    INFO("step " << k << ": rho " << t.rho[k] * 180 / M_PI << " deg, depth " << t.depth[k] << " m");
    REQUIRE(t.active[k] == 10);
    WedgeInput in;
    in.alpha = t.alpha[k];
    in.rho = t.rho[k];
    in.depth = t.depth[k];
    const FeeResult fr = solveFee(soil, in, -1.0);
    const double r2d = -1.0 * toolForcePerWidth(fr, in).x();
    CHECK(std::abs(-t.resistance[k].x() - r2d) <= 0.03 * r2d);
    if (k < n - 1) r2d_sum += r2d;
  }
  // The mean acceleration over steps 2..10 against (drive - R_2D of the previous step) / m.
  const double a_mean = (t.velocity[n - 1].x() - t.velocity[1].x()) / (double(n - 2) * kDt);
  const double a_expected = (drive - r2d_sum / double(n - 2)) / kMass;
  MESSAGE("driven through: mean acceleration " << a_mean << " m/s^2, (drive - R_2D) / m = " << a_expected
          << " m/s^2 (R at 0.3 m, 60 deg: " << R << " N)");
  CHECK(std::abs(a_mean - a_expected) <= 0.03 * a_expected);
}

TEST_CASE("dynamic tool: an oblique drive (30 and 45 deg to the cutting direction) is resisted by |F| against its motion") {
  // The one-sided failure constraint (docs/wedge_physics.md, docs/model.md section 8): the
  // soil resists with up to |F| (the previous step's FEE force) in any direction that pushes
  // into it, and cannot pull. A drive D well above |F| at theta to the cut: the load that
  // would halt the tool, -m v_free / dt with v_free = v + D dt / m, points against the motion
  // (into the soil), exceeds |F| and is cut to |F|. So dv = (D - |F| v_free / |v_free|) dt / m:
  // the plate slides sideways too, but against |F| along its own velocity, not freely.
  const SoilParams soil = loadSceneJson(tinyCutScene(), TERRACUT_TEST_DATA).soil;
  const double R = analyticResistance(soil);
  for (double theta_deg : {30.0, 45.0}) {
    CAPTURE(theta_deg);
    const double th = theta_deg * M_PI / 180.0;
    const double D = 4.0 * R / std::cos(th);  // along the cut, 4 R as in the test above
    json doc = dynamicScene(D * std::cos(th), 0.1);
    doc["tool"]["motion"]["drive_force"] = json::array({D * std::cos(th), D * std::sin(th), 0.0});
    const Track t = runDynamic(doc);
    const size_t n = t.position.size();
    REQUIRE(n == 11);
    const Vec3 drive(D * std::cos(th), D * std::sin(th), 0.0);
    // Step 1, from rest: v_free = D dt / m along the drive, cut to the initial placement's
    // bound |F_0| against it (the FEE of the attempted motion, whose slice velocities are
    // projected onto the slicing planes: R within 3%). Until 2026-12-25 step 1 was free.
    CHECK((t.velocity[1] - (D - R) / kMass * kDt * drive.normalized()).norm() <= 0.03 * R / kMass * kDt);
    for (size_t k = 2; k < n; ++k) {
      INFO("step " << k);
      REQUIRE(t.active[k - 1] > 0);
      const Vec3 v_free = t.velocity[k - 1] + drive / kMass * kDt;
      REQUIRE(v_free.dot(t.resistance[k - 1]) < 0.0);  // the motion pushes into the soil
      const Vec3 expected = (drive - t.resistance[k - 1].norm() * v_free.normalized()) / kMass * kDt;
      const Vec3 dv = t.velocity[k] - t.velocity[k - 1];
      // 1e-3 of the drive's dv: Bullet integrates in single precision.
      CHECK((dv - expected).norm() <= 1e-3 * D / kMass * kDt);
    }
  }
}

TEST_CASE("dynamic tool: pulled backwards away from the soil it faces it accelerates freely with D / m") {
  // A vertical plate (normal +x, x in [-0.05, 0]) 0.3 m deep, the grid starting at x = -0.03
  // inside the plate: all the soil is in front of it. Pulled along -x, its front face leaves
  // the soil face and nothing is carved, so no failure bound may hold it: v = D t / m and no
  // resistance in any step (a stale bound from the initial footprint would show here).
  // [With the grid starting on the back face, x = -0.05, the back face carves a sliver of
  // the grid's first vertex column in step 1 and the model puts the front face's full FEE
  // force (555 N) on the retreating plate: issue 12's retreating slices.]
  const double D = 1000.0;  // [N] along -x
  json doc = dynamicScene(-D, 0.1);
  doc["grid"]["min"] = json::array({-0.03, -1, -1});
  doc["tool"]["pose"]["normal"] = json::array({1, 0, 0});
  const Track t = runDynamic(doc);
  const size_t n = t.position.size();
  REQUIRE(n == 11);
  for (size_t k = 1; k < n; ++k) {
    INFO("step " << k << ": v_x " << t.velocity[k].x() << " m/s, resistance " << t.resistance[k].transpose() << " N");
    CHECK(std::abs(t.velocity[k].x() + D / kMass * kDt * double(k)) <= 1e-4 * D / kMass * kDt * double(k));
    CHECK(t.resistance[k].norm() == 0.0);
  }
}

TEST_CASE("dynamic tool, unlocked, out of soil: drive torque / inertia, a force through the centre of mass turns nothing") {
  // The DynamicTool alone (no soil: every bound 0), the 1 m x 1 m x 0.05 m plate of the tiny
  // scene, 100 kg, rotation free. Its body is the plate's box: about the width axis (local x,
  // world +y here) I = m (L^2 + t^2) / 12, a principal axis (no gyroscopic coupling).
  const auto plate = makePlateTool(1.0, 1.0, 0.05);
  Pose pose;
  pose.position = Vec3(0, 0, 0);
  pose.rotation = toolFrame(Vec3(0.866, 0, 0.5).normalized(), Vec3(0, 1, 0));
  const Vec3 width = pose.dirToWorld(Vec3::UnitX());
  REQUIRE((width - Vec3(0, 1, 0)).norm() < 1e-9);
  const double I = kMass * (1.0 * 1.0 + 0.05 * 0.05) / 12.0;  // [kg m^2]
  const Vec3 com = pose.toWorld(Vec3(0.0, 0.5, -0.025));
  MotionConfig mc;
  mc.type = MotionType::Dynamic;
  mc.mass = kMass;
  mc.lock_rotation = false;
  mc.hold_weight = true;
  SUBCASE("a drive torque about the width axis: omega = tau t / I, the centre of mass stays put") {
    const double tau = 20.0;  // [N m]
    mc.drive_force = Vec3::Zero();
    mc.drive_torque = tau * width;
    DynamicTool tool(mc, *plate, pose, Vec3(0, 0, -9.81));
    for (int k = 1; k <= 20; ++k) {
      const ToolState s = tool.step(kDt);
      INFO("step " << k);
      CHECK(std::abs(s.angular_velocity.dot(width) - tau / I * kDt * k) <= 1e-4 * tau / I * kDt * k);
      // Off-axis: Bullet's single-precision round-off only (1e-6 of omega).
      CHECK((s.angular_velocity - s.angular_velocity.dot(width) * width).norm() <= 1e-6 * tau / I * kDt * k);
      // The origin turns about the centre of mass: com = origin + R com_local is fixed.
      CHECK((s.pose.toWorld(Vec3(0.0, 0.5, -0.025)) - com).norm() < 1e-6);
    }
  }
  SUBCASE("an external force through the centre of mass (given with its moment about the origin): no rotation, a = F / m") {
    mc.drive_force = Vec3::Zero();
    DynamicTool tool(mc, *plate, pose, Vec3(0, 0, -9.81));
    const Vec3 F(300.0, 0.0, 200.0);
    tool.setExternalLoad(F, (com - pose.position).cross(F));
    for (int k = 1; k <= 10; ++k) {
      const ToolState s = tool.step(kDt);
      INFO("step " << k);
      CHECK(s.angular_velocity.norm() <= 1e-6);
      CHECK((s.velocity - F / kMass * kDt * k).norm() <= 1e-4 * F.norm() / kMass * kDt * k);
    }
  }
  SUBCASE("the same force at the origin: angular acceleration ((origin - com) x F) / I in the first step") {
    mc.drive_force = Vec3::Zero();
    DynamicTool tool(mc, *plate, pose, Vec3(0, 0, -9.81));
    const Vec3 F(300.0, 0.0, 200.0);
    tool.setExternalLoad(F, Vec3::Zero());
    const ToolState s = tool.step(kDt);
    const Vec3 alpha = (pose.position - com).cross(F) / I;
    REQUIRE(alpha.norm() > 1.0);
    CHECK((s.angular_velocity - alpha * kDt).norm() <= 1e-4 * alpha.norm() * kDt);
  }
}

TEST_CASE("dynamic tool: out of the soil it accelerates freely with drive / mass") {
  // Ground 0.5 m lower: the plate's edge is 0.2 m above the soil and never touches it
  // (falling under gravity, hold_weight false, it drops 0.11 m in 0.15 s).
  const double a = 1000.0 / kMass;  // 10 m/s^2
  for (bool hold_weight : {true, false}) {
    INFO("hold_weight " << hold_weight);
    const double duration = hold_weight ? 0.5 : 0.15;
    json doc = dynamicScene(1000.0, duration);
    doc["terrain"]["height"] = -0.5;
    doc["tool"]["motion"]["hold_weight"] = hold_weight;
    const Track t = runDynamic(doc);
    const size_t n = t.position.size();
    REQUIRE(n == size_t(std::lround(duration / kDt)) + 1);
    const double T = double(n - 1) * kDt;
    CHECK(t.velocity.back().x() == doctest::Approx(a * T).scale(0).epsilon(0.01));
    // Bullet's semi-implicit Euler: x_n = a dt^2 n (n + 1) / 2, which differs from the
    // continuous a T^2 / 2 by a T dt / 2 (1/n relative); check both.
    const double dx = t.position.back().x() - t.position[0].x();
    CHECK(dx == doctest::Approx(a * kDt * kDt * double(n - 1) * double(n) / 2.0).scale(0).epsilon(1e-3));
    CHECK(std::abs(dx - 0.5 * a * T * T) < 0.5 * a * T * kDt * 1.01);
    const double g = hold_weight ? 0.0 : -9.81;
    if (hold_weight)
      CHECK(std::abs(t.velocity.back().z()) < 1e-9);
    else
      CHECK(t.velocity.back().z() == doctest::Approx(g * T).scale(0).epsilon(0.01));
    CHECK(std::abs(t.velocity.back().y()) < 1e-9);
    for (size_t k = 1; k < n; ++k) CHECK(t.resistance[k].norm() == 0.0);
  }
}

namespace {

/// A free 100 kg plate (no soil): the failure bound is set by hand.
struct BareTool {
  std::unique_ptr<ToolShape> shape = makePlateTool(1.0, 0.5, 0.05);
  MotionConfig config;
  std::unique_ptr<DynamicTool> tool;
  explicit BareTool(const Vec3& drive) {
    config.type = MotionType::Dynamic;
    config.mass = kMass;
    config.drive_force = drive;
    tool = std::make_unique<DynamicTool>(config, *shape, Pose(), Vec3(0, 0, -9.81));
  }
};

}  // namespace

TEST_CASE("dynamic tool: carried soil adds its mass: drive / (m + m_c), the velocity kept when it joins or leaves") {
  // Out of the soil (every bound 0), 100 kg pushed with 1000 N along x, the machine holding
  // the weight: 10 m/s^2 alone, 1000 / 160 = 6.25 m/s^2 carrying 60 kg (its weight is the
  // particles' external load, not part of this test).
  BareTool bare(Vec3(1000.0, 0.0, 0.0));
  DynamicTool& tool = *bare.tool;
  double v = 0.0;  // [m/s], the expected speed
  for (int k = 1; k <= 30; ++k) {
    if (k == 11) tool.setCarriedMass(60.0);
    if (k == 21) tool.setCarriedMass(0.0);
    const double a = k <= 10 || k > 20 ? 10.0 : 1000.0 / 160.0;  // [m/s^2]
    v += a * kDt;
    const ToolState s = tool.step(kDt);
    INFO("step " << k);
    CHECK(tool.mass() == (k <= 10 || k > 20 ? kMass : kMass + 60.0));
    CHECK(s.velocity.x() == doctest::Approx(v).scale(0).epsilon(1e-5));
    CHECK(std::abs(s.velocity.z()) < 1e-9);  // the weight still held after the mass changed
  }
  CHECK(v == doctest::Approx(10.0 * 0.2 + 6.25 * 0.1).epsilon(1e-12));
  CHECK_THROWS_AS(tool.setCarriedMass(-1.0), Error);
}

TEST_CASE("dynamic tool: the failure bound is |F| along the motion, not |F . e_i| per axis") {
  // The FEE force along the tool's x axis, the drive at 45 deg to the tool axes (x and y):
  // per-axis bounds |F . e_i| = (|F|, 0, 0) would leave the drive's y part unresisted.
  const double F = 2000.0;  // [N]
  const Vec3 resist(-F, 0, 0);
  const Vec3 dir = Vec3(1, 1, 0).normalized();
  SUBCASE("0.9 |F| halts the tool") {
    BareTool b(0.9 * F * dir);
    for (int k = 0; k < 50; ++k) {
      b.tool->setResistance(resist, Vec3::Zero());
      b.tool->step(kDt);
    }
    CHECK(b.tool->state().velocity.norm() < 1e-4);
    CHECK(b.tool->state().pose.position.norm() < 1e-6);
    CHECK(b.tool->halted());
    // It pushes back with exactly the drive, |0.9 F| <= |F|.
    CHECK((b.tool->constraintForce() + 0.9 * F * dir).norm() < 1e-6 * F);
  }
  SUBCASE("1.1 |F| moves with (|drive| - |F|) / m along the drive") {
    BareTool b(1.1 * F * dir);
    const int steps = 50;
    for (int k = 0; k < steps; ++k) {
      b.tool->setResistance(resist, Vec3::Zero());
      b.tool->step(kDt);
    }
    const Vec3 v = b.tool->state().velocity;
    const double a_expected = (1.1 * F - F) / kMass;  // 2 m/s^2
    const double a = v.norm() / (steps * kDt);
    MESSAGE("1.1 |F|: acceleration " << a << " m/s^2, expected " << a_expected);
    CHECK(std::abs(a - a_expected) < 0.10 * a_expected);
    CHECK(v.normalized().dot(dir) > 1.0 - 1e-6);
    // The soil never resists with more than |F|.
    CHECK(b.tool->constraintForce().norm() <= F * (1.0 + 1e-6));
  }
  SUBCASE("drawn straight back out of the soil it accelerates freely (the soil cannot pull)") {
    BareTool b(Vec3(-0.5 * F, 0, 0));
    for (int k = 0; k < 10; ++k) {
      b.tool->setResistance(resist, Vec3::Zero());
      b.tool->step(kDt);
    }
    CHECK(b.tool->constraintForce().norm() < 1e-9);
    CHECK(b.tool->state().velocity.x() == doctest::Approx(-0.5 * F / kMass * 10 * kDt).scale(0).epsilon(1e-4));
  }
  SUBCASE("drawn back obliquely (45 deg to the resisting direction) nothing holds it either, not even sideways") {
    // The halting load then has a part along e_F < 0 (the tool leaves the soil face) and a
    // part across it; projecting onto the half ball would keep the cross part (0.35 D here)
    // as a sideways force from soil the tool no longer touches.
    const Vec3 drive = 0.5 * F * Vec3(-1, 1, 0).normalized();
    BareTool b(drive);
    for (int k = 0; k < 10; ++k) {
      b.tool->setResistance(resist, Vec3::Zero());
      b.tool->step(kDt);
    }
    CHECK(b.tool->constraintForce().norm() < 1e-9);
    const Vec3 v_expected = drive / kMass * (10 * kDt);
    CHECK((b.tool->state().velocity - v_expected).norm() < 1e-4 * v_expected.norm());
  }
}

// ---- issue 12 item 5: a dynamic tool at rest meets the resistance of the direction it is pushed ----
namespace {

/// |F| [N] of the 1 m plate's 2D wedge (rho, depth, alpha) pushed horizontally along +x at
/// 1 m/s (cutting.velocity_beta static, the default): the FEE force for the motion a drive
/// along +x attempts, computed independently of the 3D model.
double feeAlongDrive(const SoilParams& soil, double alpha, double rho, double depth) {
  WedgeInput in;
  in.alpha = alpha;
  in.rho = rho;
  in.depth = depth;
  const FeeResult r = solveFeeWithVelocity(soil, in, Vec2(1.0, 0.0), -1.0, VelocityBeta::Static);
  REQUIRE(r.active);
  REQUIRE_FALSE(r.singular);
  return 1.0 * toolForcePerWidth(r, in).norm();
}

struct BoundTrack {
  std::vector<double> speed, bound, moved;  ///< [m/s], |resistance bound| [N], |dx| of the step [m]
  std::vector<double> vx;                   ///< [m/s]
  std::vector<double> rho, depth, alpha;    ///< the step's logged wedge (0 when nothing was cut)
  std::vector<bool> halted;
};

BoundTrack runBound(const json& doc) {
  const Scene scene = loadSceneJson(doc, TERRACUT_TEST_DATA);
  Simulation sim(scene);
  BoundTrack t;
  Vec3 p = sim.toolState().pose.position;
  while (!sim.done()) {
    sim.step();
    const json& dyn = sim.lastRecord()["dynamics"];
    const Vec3 b(dyn["resistance_force"][0].get<double>(), dyn["resistance_force"][1].get<double>(),
                 dyn["resistance_force"][2].get<double>());
    t.speed.push_back(sim.toolState().velocity.norm());
    t.vx.push_back(sim.toolState().velocity.x());
    t.bound.push_back(b.norm());
    t.moved.push_back((sim.toolState().pose.position - p).norm());
    p = sim.toolState().pose.position;
    t.rho.push_back(sim.cutting().rho_mean);
    t.depth.push_back(sim.cutting().depth_mean);
    t.alpha.push_back(sim.cutting().alpha_mean);
    t.halted.push_back(sim.dynamicTool()->halted());
  }
  return t;
}

}  // namespace

TEST_CASE("dynamic tool at rest: a drive of 0.9 of the FEE force along it halts the plate and keeps it halted") {
  // From rest, the plate meets the bound of its initial placement in its first step, so it
  // never moves, and it must stay stopped. (Until 2026-12-25 its first step was free and the
  // soil's motor then decelerated it at (|F| - D) / m: 13 mm and 0.65 mm of travel.) The bound
  // is the FEE of the motion the tool attempts, v* = v + dt D / m: with 2000 kg, dt D / m is
  // 0.9 cm/s, below the incipient speed (0.1 m/s): Eq. 3 along +x at that speed, delta' = delta.
  // (Evaluated with the tool's own velocity, as before, the last steps before the halt saw
  // |v| < 1 cm/s, delta' -> 0 and a bound ~1/3 lower than the drive's: the plate crept on.)
  const SoilParams soil = loadSceneJson(tinyCutScene(), TERRACUT_TEST_DATA).soil;
  const double F0 = feeAlongDrive(soil, 0.0, M_PI / 3.0, 0.3);
  for (double mass : {100.0, 2000.0}) {
    CAPTURE(mass);
    const double D = 0.9 * F0;
    json doc = dynamicScene(D, mass > 1000.0 ? 1.5 : 0.6);
    doc["tool"]["motion"]["mass"] = mass;
    const BoundTrack t = runBound(doc);
    const size_t n = t.speed.size();
    // The halt: the first step after which the plate never moves again.
    size_t halt = n;
    while (halt > 0 && t.halted[halt - 1]) --halt;
    REQUIRE(halt < n / 2);  // at least half of the run at rest
    double travel = 0.0;
    for (size_t k = 0; k < halt; ++k) travel += t.moved[k];
    for (size_t k = halt; k < n; ++k) {
      INFO("step " << k + 1);
      CHECK(t.speed[k] < 1e-4);
      CHECK(t.moved[k] < 1e-6);
    }
    CHECK(halt == 0);  // held from the first step
    CHECK(travel < 1e-6);
    // The bound that holds it: the FEE along the drive of the wedge it last cut (2D, 3%), above
    // D; a plate that never moved cut only its initial placement (flat ground, 60 deg, 0.3 m).
    size_t last_cut = halt;
    while (last_cut > 0 && t.depth[last_cut - 1] == 0.0) --last_cut;
    const size_t c = last_cut > 0 ? last_cut - 1 : 0;
    const double alpha = last_cut > 0 ? t.alpha[c] : 0.0, rho = last_cut > 0 ? t.rho[c] : M_PI / 3.0,
                 depth = last_cut > 0 ? t.depth[c] : 0.3;
    const double F2d = feeAlongDrive(soil, alpha, rho, depth);
    MESSAGE(mass << " kg: halted after step " << halt << " (" << travel << " m), held " << n - halt
                 << " steps; bound " << t.bound.back() << " N, 2D FEE along the drive " << F2d << " N (rho "
                 << rho * 180 / M_PI << " deg, depth " << depth << " m), drive " << D << " N");
    CHECK(std::abs(t.bound.back() - F2d) <= 0.03 * F2d);
    CHECK(t.bound.back() > D);
  }
}

TEST_CASE("dynamic tool at rest: a drive of 1.1 of the FEE force along it moves off with (drive - |F|) / m") {
  const SoilParams soil = loadSceneJson(tinyCutScene(), TERRACUT_TEST_DATA).soil;
  const double F0 = feeAlongDrive(soil, 0.0, M_PI / 3.0, 0.3);
  for (double mass : {100.0, 2000.0}) {
    CAPTURE(mass);
    const double D = 1.1 * F0;
    const int steps = mass > 1000.0 ? 30 : 12;
    json doc = dynamicScene(D, steps * kDt);
    doc["tool"]["motion"]["mass"] = mass;
    const BoundTrack t = runBound(doc);
    const size_t n = t.speed.size();
    REQUIRE(n == size_t(steps));
    // Steps 2..n: dv = (D - |F of the previous step|) / m dt along +x; the bound against the
    // 2D FEE along the drive of each step's logged wedge (3%).
    double bound_sum = 0.0;
    for (size_t k = 1; k < n; ++k) {
      INFO("step " << k + 1);
      REQUIRE(t.depth[k - 1] > 0.0);
      const double F2d = feeAlongDrive(soil, t.alpha[k - 1], t.rho[k - 1], t.depth[k - 1]);
      CHECK(std::abs(t.bound[k - 1] - F2d) <= 0.03 * F2d);
      bound_sum += t.bound[k - 1];
      CHECK(t.vx[k] > t.vx[k - 1]);
    }
    const double a = (t.vx[n - 1] - t.vx[0]) / (double(n - 1) * kDt);
    const double a_expected = (D - bound_sum / double(n - 1)) / mass;
    MESSAGE(mass << " kg: acceleration " << a << " m/s^2, (D - |F|) / m = " << a_expected << " m/s^2, with the 2D |F| "
                 << (D - F0) / mass << " m/s^2");
    CHECK(std::abs(a - a_expected) <= 0.10 * a_expected);
  }
}

// ---- the rotational half of the one-sided failure constraint (docs/wedge_physics.md, "The failure
// constraint of the dynamic tool"): an unlocked tool whose moment bound is set by hand ----
namespace {

/// The BareTool plate (1 m wide along local x, 0.5 m long along y, 0.05 m thick along z), rotation
/// free, at the identity pose: origin (0, 0, 0), centre of mass at the box centre (0, 0.25, -0.025) m
/// (makePlateTool: x in [-0.5, 0.5], y in [0, 0.5], z in [-0.05, 0]). The body is Bullet's box of the
/// full extents (a, b, c) = (1, 0.5, 0.05) m: about the local (= world) x axis, a principal axis,
/// I_x = m (b^2 + c^2) / 12 (btBoxShape::calculateLocalInertia), so a torque along x gives no
/// gyroscopic coupling. The machine carries the weight (hold_weight) and pushes with no force.
struct UnlockedBareTool {
  std::unique_ptr<ToolShape> shape = makePlateTool(1.0, 0.5, 0.05);
  MotionConfig config;
  std::unique_ptr<DynamicTool> tool;
  explicit UnlockedBareTool(const Vec3& drive_torque) {
    config.type = MotionType::Dynamic;
    config.mass = kMass;
    config.drive_force = Vec3::Zero();
    config.drive_torque = drive_torque;
    config.lock_rotation = false;
    config.hold_weight = true;
    tool = std::make_unique<DynamicTool>(config, *shape, Pose(), Vec3(0, 0, -9.81));
  }
};

constexpr double kIx = kMass * (0.5 * 0.5 + 0.05 * 0.05) / 12.0;  ///< 2.1042 [kg m^2]
const Vec3 kComLocal(0.0, 0.25, -0.025);                          ///< [m]

}  // namespace

TEST_CASE("dynamic tool, unlocked: a soil moment |M| set about the origin (no force) halts 0.9 |M| and passes 1.1 |M| less |M|") {
  // The soil resists a rotation about +x with M = -M0 x (a moment about the origin; with no force it
  // is also the moment about the centre of mass). A drive torque along +x attempts that rotation:
  // the halting load -I w* / dt points along -x, c . e_M > 0, so the soil holds it within |M|.
  const double M0 = 400.0;  // [N m]
  const Vec3 x = Vec3::UnitX();
  const Vec3 M = -M0 * x;
  SUBCASE("0.9 |M| halts the rotation; the constraint's torque is minus the drive torque") {
    UnlockedBareTool b(0.9 * M0 * x);
    for (int k = 1; k <= 50; ++k) {
      b.tool->setResistance(Vec3::Zero(), M);
      const ToolState s = b.tool->step(kDt);
      INFO("step " << k);
      CHECK(s.angular_velocity.norm() < 1e-6);
      CHECK((b.tool->constraintTorque() + 0.9 * M0 * x).norm() <= 1e-6 * M0);
      CHECK(b.tool->constraintForce().norm() < 1e-9);
    }
    CHECK(b.tool->halted());
    CHECK(b.tool->state().pose.rotation.angularDistance(Quat::Identity()) < 1e-9);
  }
  SUBCASE("1.1 |M| spins up with (1.1 - 1) |M| / I_x; the constraint's torque is the bound M") {
    UnlockedBareTool b(1.1 * M0 * x);
    const double alpha = (1.1 - 1.0) * M0 / kIx;  // 19.01 rad/s^2
    for (int k = 1; k <= 20; ++k) {
      b.tool->setResistance(Vec3::Zero(), M);
      const ToolState s = b.tool->step(kDt);
      INFO("step " << k);
      CHECK(std::abs(s.angular_velocity.x() - alpha * kDt * k) <= 1e-3 * alpha * kDt * k);
      CHECK((s.angular_velocity - s.angular_velocity.x() * x).norm() <= 1e-6 * alpha * kDt * k);
      // The soil never resists with more than |M|; here with exactly M.
      CHECK((b.tool->constraintTorque() - M).norm() <= 1e-6 * M0);
    }
  }
  SUBCASE("turned the other way (away from the soil face, c . e_M < 0) nothing holds it: tau / I_x") {
    UnlockedBareTool b(-0.5 * M0 * x);
    const double alpha = -0.5 * M0 / kIx;
    for (int k = 1; k <= 10; ++k) {
      b.tool->setResistance(Vec3::Zero(), M);
      const ToolState s = b.tool->step(kDt);
      INFO("step " << k);
      CHECK(b.tool->constraintTorque().norm() < 1e-9);
      CHECK(std::abs(s.angular_velocity.x() - alpha * kDt * k) <= 1e-3 * std::abs(alpha) * kDt * k);
    }
  }
}

TEST_CASE("dynamic tool, unlocked: a soil force off the centre of mass bounds the moment by |(origin - com) x F|") {
  // The FEE force F = (0, 0, f) at the tool origin with no moment about the origin. Its moment about
  // the centre of mass is (origin - com) x F = (0, -0.25, 0.025) m x (0, 0, f) = (-0.25 f, 0, 0):
  // the bound |M_com| = 0.25 f, resisting a rotation about +x. The drive pushes the centre of mass
  // with nothing (v*_com = 0), so the force motor holds 0.
  const double f = 1600.0;  // [N]
  const Vec3 F(0.0, 0.0, f);
  const Vec3 x = Vec3::UnitX();
  const Vec3 M_com(-0.25 * f, 0.0, 0.0);  // -400 N m, hand-computed
  const double Mb = 0.25 * f;
  SUBCASE("0.9 |M_com| halts the rotation; the constraint's torque about the origin is minus the drive") {
    UnlockedBareTool b(0.9 * Mb * x);
    for (int k = 1; k <= 50; ++k) {
      b.tool->setResistance(F, Vec3::Zero());
      const ToolState s = b.tool->step(kDt);
      INFO("step " << k);
      CHECK(s.angular_velocity.norm() < 1e-6);
      CHECK(b.tool->constraintForce().norm() < 1e-9);
      CHECK((b.tool->constraintTorque() + 0.9 * Mb * x).norm() <= 1e-6 * Mb);
    }
    CHECK(b.tool->halted());
  }
  SUBCASE("1.1 |M_com|: the constraint's torque is M_com exactly, the rotation (1.1 |M_com| - |M_com|) / I_x") {
    UnlockedBareTool b(1.1 * Mb * x);
    b.tool->setResistance(F, Vec3::Zero());
    ToolState s = b.tool->step(kDt);
    // First step from the identity pose: the arm is exactly (0, -0.25, 0.025) m.
    CHECK((b.tool->constraintTorque() - M_com).norm() <= 1e-9 * Mb);
    CHECK(b.tool->constraintForce().norm() < 1e-9);
    const double alpha = (1.1 - 1.0) * Mb / kIx;  // 19.01 rad/s^2
    CHECK(std::abs(s.angular_velocity.x() - alpha * kDt) <= 1e-3 * alpha * kDt);
    // Further steps: the plate turns about x through its centre of mass, the arm turns with it
    // (F stays along world z), and the bound follows (origin - com) x F of the pose before each step.
    double w = s.angular_velocity.x();
    for (int k = 2; k <= 10; ++k) {
      const Pose before = b.tool->state().pose;
      const Vec3 arm = before.position - before.toWorld(kComLocal);
      const Vec3 m_com = arm.cross(F);
      REQUIRE(m_com.normalized().dot(-x) > 1.0 - 1e-9);
      b.tool->setResistance(F, Vec3::Zero());
      s = b.tool->step(kDt);
      INFO("step " << k);
      CHECK((b.tool->constraintTorque() - m_com).norm() <= 1e-6 * Mb);
      w += kDt * (1.1 * Mb - m_com.norm()) / kIx;
      CHECK(std::abs(s.angular_velocity.x() - w) <= 1e-3 * std::abs(w));
    }
  }
}

TEST_CASE("dynamic tool: a body flung beyond the carve's sub-steps is refused naming its keys") {
  // 1e-12 kg under 1e12 N: 1e24 m/s^2, so the first step moves some 1e20 m. The carve refuses
  // (more than 32767 sub-steps) and names dt and the tool's walls; for a dynamic tool what set
  // the step are its drive and mass, and the message names those keys too.
  json doc = dynamicScene(1e12, 0.1);
  doc["tool"]["motion"]["mass"] = 1e-12;
  Simulation sim(loadSceneJson(doc, TERRACUT_TEST_DATA));
  CHECK_THROWS_WITH_AS(sim.step(), doctest::Contains("tool.motion.mass"), Error);
  // A scripted tool's refusal keeps the carve's message alone.
  json fast = tinyCutScene();
  fast["tool"]["motion"]["velocity"] = {1e12, 0, 0};
  Simulation scripted(loadSceneJson(fast, TERRACUT_TEST_DATA));
  try {
    scripted.step();
    FAIL("a tool moving 2e10 m in a step was carved");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("32767 sub-steps") != std::string::npos);
    CHECK(std::string(e.what()).find("tool.motion") == std::string::npos);
  }
}
