// Volume budget of the step loop (SPEC section 6: soil + particles + carried = initial) and
// the dt-independence of the removed volume (SPEC section 2 step 3), through Simulation.
#include <doctest/doctest.h>

#include <algorithm>

#include "particles/particle_system.h"
#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim_helpers.h"

using namespace terracut;
using namespace terracut::simtest;
using nlohmann::json;

namespace {

Scene sceneFrom(const json& doc, const std::vector<std::string>& overrides = {}) {
  return loadSceneJson(doc, TERRACUT_TEST_DATA, overrides);
}

void runToEnd(Simulation& sim) {
  while (!sim.done()) sim.step();
}

/// Height [m] of the topmost zero crossing of the level set in the vertex column (i, j),
/// linear between the two vertices that bracket it; the grid's min z when the column holds
/// no soil.
double columnSurface(const SparseGrid& g, int i, int j) {
  for (int k = g.dims().z() - 1; k > 0; --k) {
    const double hi = g.get(i, j, k), lo = g.get(i, j, k - 1);
    if (hi >= 0.0 && lo < 0.0) return g.position(i, j, k - 1).z() + g.dx() * lo / (lo - hi);
  }
  return g.origin().z();
}

/// Soil surface height under (x, y): bilinear between the four surrounding columns.
double surfaceHeight(const SparseGrid& g, double x, double y) {
  const double fx = (x - g.origin().x()) / g.dx(), fy = (y - g.origin().y()) / g.dx();
  const int i = std::clamp(int(std::floor(fx)), 0, g.dims().x() - 2);
  const int j = std::clamp(int(std::floor(fy)), 0, g.dims().y() - 2);
  const double u = fx - i, v = fy - j;
  return (1 - u) * (1 - v) * columnSurface(g, i, j) + u * (1 - v) * columnSurface(g, i + 1, j) +
         (1 - u) * v * columnSurface(g, i, j + 1) + u * v * columnSurface(g, i + 1, j + 1);
}

}  // namespace

TEST_CASE("volume budget without particles: soil + discarded == initial to 1e-12 every step") {
  // Particles off: the removed soil leaves the model as "discarded" (= removed_total), so the
  // level set's own measurement must account for every cubic metre the carve reported.
  const Scene scene = sceneFrom(tinyCutScene(), {"duration=0.4"});
  Simulation sim(scene);
  runToEnd(sim);
  const json forces = sim.forcesJson();
  const double initial = forces["meta"]["initial_soil_volume"].get<double>();
  REQUIRE(initial > 1.0);
  REQUIRE(forces["steps"].size() == 20);
  for (const auto& s : forces["steps"]) {
    INFO("step " << s["step"].get<int>());
    const auto& v = s["volume"];
    CHECK(v["particles"].get<double>() == 0.0);
    CHECK(v["discarded"].get<double>() == v["removed_total"].get<double>());
    const double total = v["soil"].get<double>() + v["discarded"].get<double>();
    CHECK(std::abs(total - initial) / initial < 1e-12);
  }
  // The cut itself: removed_total - initial footprint = width * depth * distance
  // = 1 m * 0.3 m * 0.4 m (the plate's edges and bottom fall on vertices, where the centred
  // estimator counts half cells: exact up to the rake of the face at the trench ends).
  const double cut = forces["steps"].back()["volume"]["removed_total"].get<double>() -
                     forces["meta"]["initial_tool_carve"].get<double>();
  CHECK(cut == doctest::Approx(0.12).epsilon(0.03));
  CHECK(sim.maxBudgetError() < 1e-12);
}

TEST_CASE("volume budget with particles over the whole flat_cut experiment, no particle buried") {
  // experiments/flat_cut.json, all 400 steps, with particles on (~2100 particles at the
  // peak). At its own dx = 0.05 the run took 17 s CPU / 27 s wall on this 2-core machine
  // (shared, load ~4), which alone would break the "test module well under 30 s" rule, so
  // the test uses --set grid.dx=0.1 (12 s CPU as a `terracut run`; the scene is otherwise
  // unchanged; the particles dominate either way). The budget closed to 1.7e-16 at both dx.
  const json doc = readJson(fs::path(TERRACUT_SOURCE_DIR) / "experiments" / "flat_cut.json");
  const Scene scene = loadSceneJson(doc, std::string(TERRACUT_SOURCE_DIR) + "/experiments",
                                    {"particles.enabled=true", "grid.dx=0.1"});
  REQUIRE(scene.stepCount() == 400);
  Simulation sim(scene);
  runToEnd(sim);
  const json summary = sim.summaryJson();
  const double err = summary["volume"]["budget_max_relative_error"].get<double>();
  INFO("budget_max_relative_error = " << err);
  CHECK(err < 0.01);
  CHECK(summary["volume"]["budget_relative_error"].get<double>() < 0.01);
  REQUIRE(sim.particles() != nullptr);
  const ParticleSystem& ps = *sim.particles();
  // The experiment must have produced particles (and merged some), or the budget is trivial.
  CHECK(summary["particles"]["peak_count"].get<int>() > 100);
  CHECK(ps.volumes().merged > 0.0);
  CHECK(summary["volume"]["particles"].get<double>() > 0.0);

  // No particle ends inside the soil by more than its radius: centre above the local soil
  // surface (topmost level-set crossing of its column) minus r.
  const double r = ps.radius();
  int buried = 0;
  double worst = 1e300;
  for (const ParticleState& p : ps.particles()) {
    const double depth_below = p.position.z() - surfaceHeight(sim.grid(), p.position.x(), p.position.y());
    worst = std::min(worst, depth_below);
    if (depth_below < -r) ++buried;
  }
  MESSAGE("flat_cut with particles: budget_max_relative_error " << err << ", " << ps.count()
          << " particles at the end, lowest centre relative to the soil surface " << worst << " m (r = " << r << ")");
  CHECK(ps.count() > 0);
  CHECK(buried == 0);
}

TEST_CASE("a tool 4x faster with a 4x larger dt removes the same volume (no tunnelling, SPEC 2.3)") {
  // Both travel 0.64 m along the same line: 64 steps of 1 cm, or 4 steps of 0.16 m = 1.6 dx
  // (4 m/s, dt 0.04 s), where the carve must sweep (sub-steps or a swept SDF). 0.5%.
  json slow = tinyCutScene();
  slow["dt"] = 0.01;
  slow["duration"] = 0.64;
  json fast = slow;
  fast["dt"] = 0.04;
  fast["duration"] = 0.16;
  fast["tool"]["motion"]["velocity"] = json::array({4, 0, 0});
  Simulation a(sceneFrom(slow)), b(sceneFrom(fast));
  runToEnd(a);
  runToEnd(b);
  REQUIRE(a.stepIndex() == 64);
  REQUIRE(b.stepIndex() == 4);
  CHECK((a.toolState().pose.position - b.toolState().pose.position).norm() < 1e-9);
  const double va = a.forcesJson()["steps"].back()["volume"]["removed_total"].get<double>();
  const double vb = b.forcesJson()["steps"].back()["volume"]["removed_total"].get<double>();
  INFO("removed: 1 m/s, dt 0.01 s: " << va << " m^3; 4 m/s, dt 0.04 s: " << vb << " m^3");
  CHECK(std::abs(va - vb) / va < 0.005);
  // The extreme: the whole 0.64 m in one step (6.4 dx).
  json jump = fast;
  jump["dt"] = 0.16;
  Simulation c(sceneFrom(jump));
  runToEnd(c);
  REQUIRE(c.stepIndex() == 1);
  const double vc = c.forcesJson()["steps"].back()["volume"]["removed_total"].get<double>();
  INFO("removed in one 0.64 m step: " << vc << " m^3");
  CHECK(std::abs(va - vc) / va < 0.005);
  // And the analytic cut: 1 m wide, 0.3 m deep, 0.64 m long beyond the initial footprint.
  const double cut = va - a.forcesJson()["meta"]["initial_tool_carve"].get<double>();
  CHECK(cut == doctest::Approx(1.0 * 0.3 * 0.64).epsilon(0.03));
}
