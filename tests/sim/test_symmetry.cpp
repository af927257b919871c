// A scene and its image under a symmetry of the grid give the same forces, rotated with it:
// a bulldozer dome like experiments/bulldozer_dome.json (dx = 0.1 m, particles off) against the
// same scene rotated by 90 deg about z. The slope sample of a cell was the mean of its
// triangles' centroids, which depends on how the case table splits the cell's polygon, and the
// rotated run's force differed by up to 0.15 % of the peak; it is now the mean of the cell's
// edge crossings (docs/slope_estimation.md section 2, "The sample of a cell"), and the runs
// agree to round-off. The dome's base radius is 1.97 m, not the experiment's 2 m: a circle of
// radius 2 about the centre passes through grid vertices such as (2.8, -0.1, 0) (1.2^2 + 1.6^2
// = 2^2), whose distance is 0 but for round-off, and the sign of that round-off differs between
// the two orientations (docs/slope_estimation.md, "The sample of a cell", says what that does).
#include "sim/sim_helpers.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

using namespace terracut::simtest;

namespace {
nlohmann::json domeScene(bool rotated) {
  // Rotation R (x, y, z) -> (-y, x, z) about the world origin: the grid's extent, the dome's
  // centre, the tool's pose and its velocity. The grid's vertices map onto the rotated grid's
  // (the extents are whole numbers of cells). The foot circle passes no vertex within 2e-4 m
  // (100 (a^2 + b^2) = 1.97^2 has no integer solution).
  nlohmann::json s = nlohmann::json::parse(R"({
    "name": "sim_symmetry_dome", "dt": 0.01, "duration": 7.5,
    "grid": {"dx": 0.1, "min": [-1.5, -4.5, -0.8], "max": [10.8, 4.5, 1.6]},
    "terrain": {"type": "dome", "height": 0.0, "center": [4.0, 1.5], "radius": 1.97, "dome_height": 0.8},
    "soil": {"gamma": 17658, "phi_deg": 35, "c": 0, "delta_deg": 20, "ca": 0, "c1": 100},
    "tool": {
      "shape": {"type": "plate", "width": 5.0, "length": 2.5, "thickness": 0.08},
      "pose": {"position": [0, 0, -0.25], "normal": [0.866, 0, 0.5], "width_axis": [0, 1, 0]},
      "motion": {"type": "linear", "velocity": [1, 0, 0]}
    },
    "cutting": {"slice_width": 0.1},
    "particles": {"enabled": false},
    "render": {"enabled": false}
  })");
  if (rotated) {
    s["grid"]["min"] = {-4.5, -1.5, -0.8};
    s["grid"]["max"] = {4.5, 10.8, 1.6};
    s["terrain"]["center"] = {-1.5, 4.0};
    s["tool"]["pose"]["normal"] = {0, 0.866, 0.5};
    s["tool"]["pose"]["width_axis"] = {-1, 0, 0};
    s["tool"]["motion"]["velocity"] = {0, 1, 0};
  }
  return s;
}

std::array<double, 3> rotate(const nlohmann::json& v) {
  return {-v[1].get<double>(), v[0].get<double>(), v[2].get<double>()};
}
double distance(const std::array<double, 3>& a, const nlohmann::json& b) {
  double s = 0.0;
  for (int i = 0; i < 3; ++i) s += (a[size_t(i)] - b[i].get<double>()) * (a[size_t(i)] - b[i].get<double>());
  return std::sqrt(s);
}
}  // namespace

TEST_CASE("the dome rotated by 90 deg about z: the same forces and moments, rotated, in every step") {
  const fs::path work = scratchDir("symmetry");
  nlohmann::json logs[2];
  for (int rotated : {0, 1}) {
    const fs::path scene = work / ("scene" + std::to_string(rotated) + ".json");
    writeText(scene, domeScene(rotated != 0).dump(2));
    const fs::path out = work / ("out" + std::to_string(rotated));
    const CommandResult r = runTerracut("run \"" + scene.string() + "\" --out \"" + out.string() + "\" --quiet", work);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    logs[rotated] = readJson(out / "forces.json");
  }
  const auto& a = logs[0]["steps"];
  const auto& b = logs[1]["steps"];
  REQUIRE(a.size() == 750);
  REQUIRE(b.size() == a.size());
  double peak_force = 0.0, peak_torque = 0.0;
  for (const auto& step : a) {
    peak_force = std::max(peak_force, distance({0, 0, 0}, step["fee"]["force"]));
    peak_torque = std::max(peak_torque, distance({0, 0, 0}, step["fee"]["torque"]));
  }
  REQUIRE(peak_force > 5e4);  // the dome is cut (72 kN at its top)
  double worst_force = 0.0, worst_torque = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst_force = std::max(worst_force, distance(rotate(a[i]["fee"]["force"]), b[i]["fee"]["force"]) / peak_force);
    worst_torque = std::max(worst_torque, distance(rotate(a[i]["fee"]["torque"]), b[i]["fee"]["torque"]) / peak_torque);
  }
  MESSAGE("largest difference, of the peak: force " << worst_force << ", torque " << worst_torque);
  CHECK(worst_force < 1e-9);
  CHECK(worst_torque < 1e-9);
  removeScratch(work);
}
