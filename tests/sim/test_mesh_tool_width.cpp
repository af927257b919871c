// A mesh tool's width is known once its OBJ is read: the slice-width checks that the loader
// applies to plates, boxes and buckets (at most twice the width, at most kMaxSlices slices)
// apply to it then (Simulation's constructor; docs/hostile_input.md "Limits"). A 2e11 m wide
// box mesh was accepted and lost half its slices in one step of five.
#include <doctest/doctest.h>

#include <string>

#include "core/error.h"
#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim_helpers.h"

using namespace terracut;
using namespace terracut::simtest;
using nlohmann::json;

namespace {
/// A closed, outward box mesh x in [-w/2, w/2], y in [0, 0.8], z in [-0.05, 0] (the plate's
/// frame: x is the width axis).
std::string boxObj(double w) {
  const std::string a = std::to_string(-0.5 * w), b = std::to_string(0.5 * w);
  return "v " + a + " 0 -0.05\nv " + b + " 0 -0.05\nv " + b + " 0.8 -0.05\nv " + a + " 0.8 -0.05\n" +
         "v " + a + " 0 0\nv " + b + " 0 0\nv " + b + " 0.8 0\nv " + a + " 0.8 0\n" +
         "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
}

/// The message of the SceneError that constructing the scene's Simulation throws ("" if none).
std::string refusal(const fs::path& dir, double width) {
  const fs::path obj = dir / ("box_" + std::to_string(width) + ".obj");
  std::ofstream(obj) << boxObj(width);
  json doc = tinyCutScene();
  doc["tool"]["shape"] = {{"type", "mesh"}, {"path", obj.string()}};
  const Scene scene = loadSceneJson(doc, dir.string());
  try {
    Simulation sim(scene);
  } catch (const SceneError& e) {
    CHECK(e.keyPath() == "cutting.slice_width");
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("a mesh tool's width bounds the slice width as a plate's does") {
  const fs::path dir = scratchDir("mesh_tool_width");
  CHECK(refusal(dir, 1.0).empty());    // 10 slices of 0.1 m
  CHECK(refusal(dir, 0.05).empty());   // a tine half a slice wide: twice its width is allowed
  const std::string wide = refusal(dir, 2e4);  // 2e5 slices
  CAPTURE(wide);
  CHECK(wide.find("into more than 100000 slices") != std::string::npos);
  CHECK(wide.find("along its x axis") != std::string::npos);
  const std::string narrow = refusal(dir, 0.02);  // 0.1 m slices are 5x its width
  CAPTURE(narrow);
  CHECK(narrow.find("more than twice the 0.02 m wide tool") != std::string::npos);
  removeScratch(dir);
}
