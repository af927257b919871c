// A cut on a heightmap terrain equals the same cut on the analytic plane wherever the
// heightmap is that plane within the wedge's reach (docs/model.md section 1, "Heightmaps"):
// the grid's band, hence the carve, the slope lines and the FEE, do not see a cliff farther off.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim_helpers.h"

using namespace terracut;
using namespace terracut::simtest;
using nlohmann::json;

TEST_CASE("terrain cut: flat ground before a pit edge cuts as the plane does (heightmap)") {
  // The tiny plate cut at dx = 0.05 m, 0.3 m deep, towards a pit 1.5 m deep whose edge lies
  // at x = 2.5 m: the wedge's front (about 0.56 m ahead of the tip) ends the 0.5 s run at
  // x = 1.66 m, 0.84 m short of the edge. The heightmap is 2.5 cm per pixel, so its wall is a
  // slope of 60 across one pixel. Before the band-limited bound the band's values were
  // divided by up to sqrt(1 + 60^2) wherever |z - h| exceeded 3.5 pixels: this run then had
  // no active slice in its fourth step, and the 3 m plate of docs/slope_estimation.md's pit
  // (0.5 m deep) lost every slope sample in 90 of its 185 steps on flat ground.
  const fs::path dir = scratchDir("terrain_cut");
  const int w = 181, h = 81;  // [0, 4.5] x [0, 2] m
  std::string pgm = "P5 " + std::to_string(w) + " " + std::to_string(h) + " 255\n";
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) pgm += char(c * 4.5 / (w - 1) < 2.5 ? 255 : 0);
  writeText(dir / "pit.pgm", pgm);
  json plane = tinyCutScene();
  plane["dt"] = 0.02;
  plane["duration"] = 0.5;
  plane["grid"] = {{"dx", 0.05}, {"min", {0.05, 0.05, -2.0}}, {"max", {4.45, 1.95, 0.6}}};
  plane["tool"]["pose"]["position"] = {0.6, 1.0, -0.3};
  json pit = plane;
  pit["terrain"] = {{"type", "heightmap"}, {"path", (dir / "pit.pgm").string()},
                    {"size", {4.5, 2.0}}, {"height_range", {-1.5, 0.0}}};
  Simulation a(loadSceneJson(plane, TERRACUT_TEST_DATA)), b(loadSceneJson(pit, TERRACUT_TEST_DATA));
  int steps = 0;
  while (!a.done()) {
    a.step();
    b.step();
    ++steps;
    CAPTURE(steps);
    REQUIRE(a.cutting().slices_active > 0);
    CHECK(b.cutting().slices_active == a.cutting().slices_active);
    // The heightmap's flat part is exactly z = 0 (grey 255 maps to 0.0), so the band there is
    // the plane's, bit for bit; 1e-9 only leaves room for the last digits of the sums.
    CHECK((b.cutting().force - a.cutting().force).norm() <= 1e-9 * a.cutting().force.norm());
  }
  CHECK(steps == 25);
  removeScratch(dir);
}

TEST_CASE("terrain cut: a ground at grid.max z cuts as on a grid with room above, whatever the extent's remainder") {
  // The tiny plate cut 0.3 m deep on a grid whose top is the ground (grid.max z = 0) and whose
  // height is not a whole number of cells (1.03 m and 1.07 m at dx = 0.1 m). The grid used to
  // end at its last whole cell, 3 or 7 cm below the ground: the surface lay outside it and the
  // slope march found only the trench's faces (at 1.07 m 1 or 2 of the 10 slices active and the
  // force 84-100 % short in every step; at 1.03 m no force in 4 steps of 10, 5-13 % off in the
  // rest). Its last vertex now reaches grid.max or lies beyond it, and the cut is that of the
  // grid with 0.6 m of air above, whose vertices sit at other heights: a plane's band is
  // linear in z, so the surface, the depth and the force agree to the 3 % of the model's
  // flat-ground tests (docs/testing.md; measured: equal to 1e-4).
  json ref = tinyCutScene();
  Simulation a(loadSceneJson(ref, TERRACUT_TEST_DATA));
  std::vector<Vec3> force_ref;
  while (!a.done()) {
    a.step();
    REQUIRE(a.cutting().slices_active > 0);
    force_ref.push_back(a.cutting().force);
  }
  for (const double zmin : {-1.03, -1.07}) {
    CAPTURE(zmin);
    json top = ref;
    top["grid"]["min"] = {-1, -1, zmin};
    top["grid"]["max"] = {3.5, 1, 0.0};
    Simulation b(loadSceneJson(top, TERRACUT_TEST_DATA));
    CHECK(b.grid().position(0, 0, b.grid().dims().z() - 1).z() >= 0.0);
    size_t k = 0;
    while (!b.done()) {
      b.step();
      REQUIRE(k < force_ref.size());
      CAPTURE(k);
      CHECK(b.cutting().slices_active == 10);
      CHECK((b.cutting().force - force_ref[k]).norm() <= 0.03 * force_ref[k].norm());
      ++k;
    }
    CHECK(k == force_ref.size());
  }
}
