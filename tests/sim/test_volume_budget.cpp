// Volume budget of the step loop (docs/model.md section 6: soil + particles + carried = initial) and
// the dt-independence of the removed volume (docs/model.md section 2 step 3), through Simulation.
#include <doctest/doctest.h>

#include <algorithm>

#include "levelset/volume.h"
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

/// The level set at x [m]: trilinear between the eight surrounding vertices.
double phiAt(const SparseGrid& g, const Vec3& x) {
  const Vec3 f = (x - g.origin()) / g.dx();
  const int i = std::clamp(int(std::floor(f.x())), 0, g.dims().x() - 2);
  const int j = std::clamp(int(std::floor(f.y())), 0, g.dims().y() - 2);
  const int k = std::clamp(int(std::floor(f.z())), 0, g.dims().z() - 2);
  const double u = f.x() - i, v = f.y() - j, w = f.z() - k;
  double phi = 0.0;
  for (int c = 0; c < 8; ++c) {
    const int a = c & 1, b = (c >> 1) & 1, e = c >> 2;
    phi += (a ? u : 1 - u) * (b ? v : 1 - v) * (e ? w : 1 - w) * g.get(i + a, j + b, k + e);
  }
  return phi;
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

/// The budget of the step just taken, from independent numbers, relative to the initial soil:
///   |fresh soil + (live + lost + carried) 4/3 pi r^3 + pending - initial| / initial,
/// the soil measured from scratch (totalVolume), the particles counted, the pending volume the
/// step's record logs beyond the live particles.
double independentBudgetError(const Simulation& sim, const Scene& scene) {
  const ParticleSystem& ps = *sim.particles();
  const ParticleVolumes& v = ps.volumes();
  const double r = ps.radius();
  const double vp = 4.0 / 3.0 * M_PI * r * r * r;
  const double soil = totalVolume(sim.grid(), scene.grid.volume);
  const double pending = sim.lastRecord()["volume"]["particles"].get<double>() - v.live;
  const double budget = soil + (double(ps.count()) + double(v.lost_count) + double(v.carried_count)) * vp + pending;
  return std::abs(budget - sim.initialVolume()) / sim.initialVolume();
}

}  // namespace

TEST_CASE("volume budget without particles: logged soil = the grid's volume from scratch, each cell of travel removes w dx (d + t n_z)") {
  // Particles off. Two checks independent of the step loop's own accounting:
  // (1) the logged soil term (the incremental VolumeTracker) equals the grid's total volume
  //     recomputed from scratch (totalVolume) after every step, to round-off;
  // (2) the soil removed is the analytic cut. The plate (normal (0.866, 0, 0.5), thickness
  //     t = 0.05 m) has its front edge at depth d = 0.3 m and its back-bottom edge t n_z =
  //     0.025 m lower (tests/levelset/test_carve.cpp uses the same identity), so it sweeps a
  //     trench of cross-section w (d + t n_z) = 1 m x 0.325 m: w v dt (d + t n_z) = 6.5e-3 m^3
  //     per step of 2 cm.
  // Discretisation: the tool's sampled SDF repeats with the grid, so the error of one step
  // is periodic in the travel with period dx (5 steps here) and cancels over whole cells;
  // over each 5-step window (one dx of travel) the removal is the analytic volume to 1%
  // (about the error of the centred estimator at the trench's raked ends, tests/levelset).
  const Scene scene = sceneFrom(tinyCutScene(), {"duration=0.4"});
  Simulation sim(scene);
  const double initial = sim.initialVolume();
  REQUIRE(initial > 1.0);
  constexpr double kW = 1.0, kV = 1.0, kD = 0.3, kT = 0.05, kNz = 0.5;
  const double per_step = kW * kV * scene.dt * (kD + kT * kNz);
  std::vector<double> removed_step;
  while (!sim.done()) {
    sim.step();
    INFO("step " << sim.stepIndex());
    const json v = sim.forcesJson()["steps"].back()["volume"];
    const double fresh = totalVolume(sim.grid(), scene.grid.volume);
    CHECK(std::abs(v["soil"].get<double>() - fresh) <= 1e-12 * initial);
    CHECK(v["particles"].get<double>() == 0.0);
    // soil + discarded closes on the initial volume; discarded is the carve's running sum.
    CHECK(std::abs(fresh + v["discarded"].get<double>() - initial) <= 1e-12 * initial);
    removed_step.push_back(v["removed_step"].get<double>());
  }
  REQUIRE(removed_step.size() == 20);
  // From the second cell on: in the first one the front face leaves the cells the initial
  // placement (step 0) carved only in part, which initial_tool_carve already holds (measured
  // 1.9% short there; the whole cut below includes it and closes to 1%).
  for (size_t k = 5; k + 5 <= removed_step.size(); k += 5) {
    double cell = 0.0;
    for (size_t i = k; i < k + 5; ++i) cell += removed_step[i];
    INFO("steps " << k + 1 << "-" << k + 5 << ": removed " << cell << " m^3, analytic " << 5 * per_step);
    CHECK(std::abs(cell - 5 * per_step) <= 0.01 * 5 * per_step);
  }
  // The whole cut: removed_total - initial footprint = w L (d + t n_z), L = 0.4 m.
  const json forces = sim.forcesJson();
  const double cut = forces["steps"].back()["volume"]["removed_total"].get<double>() -
                     forces["meta"]["initial_tool_carve"].get<double>();
  INFO("cut " << cut << " m^3, analytic " << kW * 0.4 * (kD + kT * kNz));
  CHECK(std::abs(cut - kW * 0.4 * (kD + kT * kNz)) <= 0.01 * kW * 0.4 * (kD + kT * kNz));
  CHECK(sim.maxBudgetError() < 1e-12);
}

TEST_CASE("the removed volume converges to the analytic cut where the ground lies between two vertex layers") {
  // The test above puts the ground z = 0 exactly on a vertex layer (grid.min z = -1, dx 0.1),
  // where the carve's error happens to be small. With the ground between layers (the grid
  // shifted by half a cell) the same cut removes 2.0 % more than w v dt (d + t n_z) per step at
  // dx 0.1 (0.5 % on the layer), 0.17 % at dx 0.05 and 0.05 % at dx 0.025 (measured
  // 2026-12-25): a discretisation error of the trench's ends and the re-distancing next to
  // them, which falls with dx. Steps 6-20, as above.
  constexpr double kPerStep = 1.0 * 1.0 * 0.02 * (0.3 + 0.05 * 0.5);  // [m^3]
  double previous = 1.0;
  for (double dx : {0.1, 0.05, 0.025}) {
    CAPTURE(dx);
    const std::string zmin = std::to_string(-1.0 - 0.5 * dx);
    const Scene scene = sceneFrom(tinyCutScene(), {"duration=0.4", "grid.dx=" + std::to_string(dx),
                                                   "grid.min=[-1,-1," + zmin + "]"});
    Simulation sim(scene);
    std::vector<double> removed_step;
    while (!sim.done()) {
      sim.step();
      removed_step.push_back(sim.forcesJson()["steps"].back()["volume"]["removed_step"].get<double>());
    }
    REQUIRE(removed_step.size() == 20);
    double cut = 0.0;
    for (size_t i = 5; i < 20; ++i) cut += removed_step[i];
    const double error = std::abs(cut / (15 * kPerStep) - 1.0);
    MESSAGE("dx " << dx << ": removed " << cut << " m^3 in steps 6-20, " << 100.0 * error << " % off the analytic");
    CHECK(error < (dx > 0.075 ? 0.03 : dx > 0.0375 ? 0.005 : 0.002));
    CHECK(error < 0.5 * previous);  // it falls at least as fast as dx
    previous = error;
  }
}

TEST_CASE("volume budget with particles that spawn, merge and leave the grid: closed to 1e-12, no particle buried") {
  // The tiny cut with particles on, in a grid narrower than the blade (y in [-0.45, 0.45]
  // against a 1 m plate): the particles spawned over the outer slices roll off the grid's
  // side faces and are "lost"; a short rest time and a high rest speed (0.05 s below
  // 0.3 m/s) make the settling ones merge back. Every
  // step the budget is recomputed from independent numbers: the grid's volume from scratch
  // (totalVolume), the live particles as count x 4/3 pi r^3, the lost ones as lost_count x
  // 4/3 pi r^3, plus the reservoirs (pending) the particle system holds:
  //   fresh soil + (live + lost) 4/3 pi r^3 + pending == initial   (1e-12 relative).
  json doc = tinyCutScene();
  doc["duration"] = 1.2;
  doc["grid"]["min"] = json::array({-1, -0.45, -1});
  doc["grid"]["max"] = json::array({3.5, 0.45, 0.6});
  doc["duration"] = 1.5;
  doc["particles"] = {{"enabled", true}, {"rest_time", 0.05}, {"rest_speed", 0.3}};
  const Scene scene = sceneFrom(doc);
  Simulation sim(scene);
  REQUIRE(sim.particles() != nullptr);
  const ParticleSystem& ps = *sim.particles();
  const double r = ps.radius();
  double worst_budget = 0.0;
  int peak = 0;
  while (!sim.done()) {
    sim.step();
    worst_budget = std::max(worst_budget, independentBudgetError(sim, scene));
    peak = std::max(peak, ps.count());
  }
  const ParticleVolumes& v = ps.volumes();
  MESSAGE("particles: peak " << peak << ", spawned " << v.spawned << ", merged " << v.merged_count << ", lost "
          << v.lost_count << ", independent budget error " << worst_budget << ", logged " << sim.maxBudgetError());
  // The scene must exercise every term, or the budget is trivial.
  REQUIRE(v.spawned > 20);
  REQUIRE(v.merged_count > 0);
  REQUIRE(v.lost_count > 0);
  CHECK(worst_budget < 1e-12);
  CHECK(sim.maxBudgetError() < 1e-12);

  // No particle ends inside the soil by more than its radius: the level set, trilinear at
  // its centre, above -r. The band is clamped to [-dx, dx] and r <= dx here, so a centre
  // deeper than r reads phi = -dx <= -r. The column's topmost crossing is not the measure: a
  // particle may lie under an overhang of merged soil (the level set carries no gravity, and
  // a lump merged where particles came to rest on the blade's face stays there; measured:
  // one of the 43 particles left at the end, 0.17 m under such a lump with phi > 0 at its
  // centre); those are counted and reported, not called buried.
  const SparseGrid& g = sim.grid();
  REQUIRE(r <= g.dx());
  int buried = 0, overhung = 0;
  for (const ParticleState& p : ps.particles()) {
    if (phiAt(g, p.position) <= -r) ++buried;
    if (p.position.z() - surfaceHeight(g, p.position.x(), p.position.y()) < -r) ++overhung;
  }
  MESSAGE(overhung << " of " << ps.count() << " particles lie more than r below their column's topmost soil surface");
  CHECK(ps.count() > 0);
  CHECK(buried == 0);
}

TEST_CASE("a tool 4x faster with a 4x larger dt removes the same volume (no tunnelling, docs/model.md section 2.3)") {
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
  // And the analytic cut beyond the initial footprint: w L (d + t n_z) = 1 m x 0.64 m x
  // (0.3 + 0.05 x 0.5) m (the plate's back-bottom edge is t n_z below its front edge).
  const double cut = va - a.forcesJson()["meta"]["initial_tool_carve"].get<double>();
  INFO("cut " << cut << " m^3, analytic " << 0.64 * 0.325);
  CHECK(std::abs(cut - 1.0 * 0.64 * (0.3 + 0.05 * 0.5)) <= 0.01 * 0.64 * 0.325);
}

TEST_CASE("volume budget with a bucket: the soil it scoops is carried, closed to 1e-12 with the carried term") {
  // A 1 m bucket drags 0.15 m deep through flat soil for 1.5 s with its floor at 30 deg,
  // then lifts out and tilts its cavity upwards; particles on. Every step the budget is
  // recomputed from independent numbers, as in the test above, now with the carried ones:
  //   fresh soil + (live + lost + carried) 4/3 pi r^3 + pending == initial   (1e-12 relative).
  // The grid's change log must report every merge into the block it last logged (a missed
  // one left the budget a particle short for 50 steps here: sparse_grid.h, changeCursor()).
  const json doc = json::parse(R"({
    "name": "bucket_scoop", "dt": 0.01, "duration": 3.5,
    "grid": {"dx": 0.05, "min": [-1, -0.8, -0.8], "max": [3, 0.8, 1.2]},
    "terrain": {"type": "plane", "height": 0.0},
    "tool": {
      "shape": {"type": "bucket", "width": 1.0, "length": 0.8, "height": 0.5, "thickness": 0.05},
      "pose": {"position": [0, 0, -0.15], "normal": [0.5, 0, 0.866], "width_axis": [0, 1, 0]},
      "motion": {"type": "keyframes", "keyframes": [
        {"t": 0},
        {"t": 1.5, "pose": {"position": [0.75, 0, -0.15]}},
        {"t": 2.5, "pose": {"position": [1.2, 0, 0.4], "normal": [-0.2, 0, 0.98]}}]}
    },
    "cutting": {"slice_width": 0.1},
    "particles": {"enabled": true},
    "render": {"enabled": false}
  })");
  const Scene scene = sceneFrom(doc);
  Simulation sim(scene);
  REQUIRE(sim.particles() != nullptr);
  const ParticleSystem& ps = *sim.particles();
  double worst_budget = 0.0;
  while (!sim.done()) {
    sim.step();
    worst_budget = std::max(worst_budget, independentBudgetError(sim, scene));
    CHECK(sim.lastRecord()["volume"]["carried"].get<double>() == ps.volumes().carried);
  }
  const ParticleVolumes& v = ps.volumes();
  MESSAGE("bucket: spawned " << v.spawned << ", carried " << v.carried_count << ", merged " << v.merged_count
          << ", lost " << v.lost_count << ", live " << ps.count() << ", independent budget error " << worst_budget);
  // Enough carried particles for the carried term and the weight below to mean something. The
  // count follows the particles' chaotic paths: 8 before the seeds' floor was measured along
  // the tool line (docs/slope_estimation.md section 2, which changed the spawn lines), 4 after.
  REQUIRE(v.carried_count >= 3);
  CHECK(std::abs(v.carried - double(v.carried_count) * ps.particleVolume()) <= 1e-14 * v.carried);
  CHECK(worst_budget < 1e-12);
  CHECK(sim.maxBudgetError() < 1e-12);
  // Held still at the end, the bucket bears the carried soil's weight (and what still rests
  // on it): at least the carried particles' m g downwards.
  const double m = scene.particles.density * ps.particleVolume();
  CHECK(-ps.toolForce().z() >= 0.999 * double(v.carried_count) * m * 9.81);
}
