// Issue 12 (docs/wedge_physics.md): particles.density defaults to soil.gamma / |g|, so a
// particle weighs what the soil it replaces weighed; summary.json lists both when a scene
// sets them apart.
#include <doctest/doctest.h>

#include <cmath>

#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim_helpers.h"

using namespace terracut;
using namespace terracut::simtest;
using nlohmann::json;

TEST_CASE("particles.density defaults to soil.gamma / |g|, summary.json names both when set apart") {
  json doc = tinyCutScene();
  doc["soil"] = {{"gamma", 15000.0}};
  doc["gravity"] = json::array({0.0, 0.0, -9.0});
  doc["particles"] = {{"enabled", true}};
  const Scene same = loadSceneJson(doc, TERRACUT_TEST_DATA);
  CHECK(same.particles.density == doctest::Approx(15000.0 / 9.0).scale(0).epsilon(1e-12));
  {
    Simulation sim(same);
    CHECK_FALSE(sim.summaryJson()["particles"].contains("density"));
  }
  doc["particles"]["density"] = 1000.0;
  const Scene apart = loadSceneJson(doc, TERRACUT_TEST_DATA);
  CHECK(apart.particles.density == 1000.0);
  Simulation sim(apart);
  const json s = sim.summaryJson()["particles"];
  CHECK(s["density"].get<double>() == 1000.0);
  CHECK(s["specific_weight"].get<double>() == doctest::Approx(9000.0).scale(0).epsilon(1e-12));
  CHECK(s["soil_gamma"].get<double>() == 15000.0);
}
