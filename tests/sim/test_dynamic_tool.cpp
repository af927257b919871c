// The soil failure constraint of a dynamic tool (SPEC section 8; sim/dynamic_tool.h): a
// plate driven by a constant force halts when the drive is below the FEE resistance of its
// cut, accelerates with (drive - resistance) / mass when above, and accelerates freely out
// of the soil.
#include <doctest/doctest.h>

#include <cmath>
#include <memory>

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
  std::vector<Vec3> position, velocity, resistance;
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
  t.halted.push_back(true);
  while (!sim.done()) {
    sim.step();
    t.position.push_back(sim.toolState().pose.position);
    t.velocity.push_back(sim.toolState().velocity);
    t.resistance.push_back(sim.cutting().force);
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
  // The first step has no FEE bound yet (documented one-step latency): it moves at most
  // drive / mass * dt^2 = 0.7 mm. After a transient of 3 steps the tool stands still.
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

TEST_CASE("dynamic tool: a drive well above the resistance accelerates with (drive - resistance) / mass") {
  const SoilParams soil = loadSceneJson(tinyCutScene(), TERRACUT_TEST_DATA).soil;
  const double R = analyticResistance(soil);
  const double drive = 4.0 * R;
  // 0.1 s: the plate reaches ~2.5 m/s and 0.13 m; the soil's downward pull (the force on a
  // 60 deg blade points 10 deg below horizontal) sinks it by only ~2 cm in that time.
  const Track t = runDynamic(dynamicScene(drive, 0.1));
  const size_t n = t.position.size();
  REQUIRE(n == 11);
  // Step 1 has no bound yet: free acceleration drive / mass.
  CHECK(t.velocity[1].x() == doctest::Approx(drive / kMass * kDt).epsilon(1e-4));
  // Every later step: the soil's motor along the motion (+x: the drive is along x and the
  // motor only opposes the motion) is at its bound, the magnitude of the previous step's
  // FEE force, so dv_x = (drive - |F(previous)|) / mass * dt. (Before issue 12 the bound
  // was per tool axis and the constraint applied F itself, dv_x = (drive + F_x) / m dt; the
  // one-sided motor of docs/wedge_physics.md resists with |F| along the motion instead.)
  // 1e-3: Bullet integrates in single precision.
  for (size_t k = 2; k < n; ++k) {
    INFO("step " << k);
    const double expected = (drive - t.resistance[k - 1].norm()) / kMass * kDt;
    CHECK(t.velocity[k].x() - t.velocity[k - 1].x() == doctest::Approx(expected).epsilon(1e-3));
    CHECK(t.position[k].x() > t.position[k - 1].x());
  }
  // Against the 2D model: mean acceleration over steps 2..10 vs (drive - R) / mass with R at
  // the initial 0.3 m depth and rho = 60 deg. 10% because the discretised slices see rho
  // between 60 and 67 deg at dx = 0.1 (up to +12% in R, i.e. -4% in the acceleration) and
  // the plate sinks by ~2 cm (depth^2: +14% in R at the end, -5% in the acceleration).
  const double a_mean = (t.velocity[n - 1].x() - t.velocity[1].x()) / (double(n - 2) * kDt);
  const double a_expected = (drive - R) / kMass;
  MESSAGE("driven through: mean acceleration " << a_mean << " m/s^2, (drive - R) / m = " << a_expected << " m/s^2");
  CHECK(a_mean == doctest::Approx(a_expected).epsilon(0.10));
  // The resistance it met is the FEE resistance (20%: the rho and depth spread above).
  double r_mean = 0.0;
  for (size_t k = 1; k < n; ++k) r_mean += -t.resistance[k].x();
  r_mean /= double(n - 1);
  CHECK(r_mean == doctest::Approx(R).epsilon(0.20));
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
    CHECK(t.velocity.back().x() == doctest::Approx(a * T).epsilon(0.01));
    // Bullet's semi-implicit Euler: x_n = a dt^2 n (n + 1) / 2, which differs from the
    // continuous a T^2 / 2 by a T dt / 2 (1/n relative); check both.
    const double dx = t.position.back().x() - t.position[0].x();
    CHECK(dx == doctest::Approx(a * kDt * kDt * double(n - 1) * double(n) / 2.0).epsilon(1e-3));
    CHECK(std::abs(dx - 0.5 * a * T * T) < 0.5 * a * T * kDt * 1.01);
    const double g = hold_weight ? 0.0 : -9.81;
    CHECK(t.velocity.back().z() == doctest::Approx(g * T).epsilon(0.01));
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
    config.type = "dynamic";
    config.mass = kMass;
    config.drive_force = drive;
    tool = std::make_unique<DynamicTool>(config, *shape, Pose(), Vec3(0, 0, -9.81));
  }
};

}  // namespace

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
    CHECK(b.tool->state().velocity.x() == doctest::Approx(-0.5 * F / kMass * 10 * kDt).epsilon(1e-4));
  }
}
