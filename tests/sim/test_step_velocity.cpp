// The velocity a scripted step hands to the FEE (docs/model.md section 2 step 1,
// Motion::stepState): that of the motion that ends the step, or the step's mean where the
// script changes inside it. Before, the FEE took the script's velocity just after the step's
// end: a keyframed cut that stopped on or inside a step logged no force for a step that carved.
#include <doctest/doctest.h>

#include <vector>

#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim_helpers.h"

using namespace terracut;
using namespace terracut::simtest;
using nlohmann::json;

namespace {

/// The tiny cut's FEE force per step [N].
std::vector<Vec3> forces(const json& doc) {
  Simulation sim(loadSceneJson(doc, TERRACUT_TEST_DATA));
  std::vector<Vec3> f;
  while (!sim.done()) {
    sim.step();
    f.push_back(sim.cutting().force);
  }
  return f;
}

/// The tiny cut at 1 m/s as keyframes: from x = 0 at t = 0 to x = `stop` at t = `stop`, then
/// held until the run's end.
json stoppingCut(double stop) {
  json doc = tinyCutScene();
  doc["duration"] = 0.16;
  doc["tool"]["motion"] = {{"type", "keyframes"},
                           {"keyframes", {{{"t", 0.0}}, {{"t", stop}, {"pose", {{"position", {stop, 0.0, -0.3}}}}}}}};
  return doc;
}

}  // namespace

TEST_CASE("a keyframed cut that stops on a step's end or inside a step keeps the force of the step that carved") {
  json linear = tinyCutScene();
  linear["duration"] = 0.16;
  const std::vector<Vec3> ref = forces(linear);  // dt 0.02: 8 steps at 1 m/s
  REQUIRE(ref.size() == 8);
  for (const Vec3& f : ref) REQUIRE(f.norm() > 100.0);

  // The stop on the end of step 5 (t = 0.1): steps 1-5 moved at 1 m/s all through, as the
  // linear cut did; the keyframes' poses differ from it by round-off only.
  const std::vector<Vec3> on_end = forces(stoppingCut(0.1));
  REQUIRE(on_end.size() == 8);
  for (int n = 0; n < 5; ++n) {
    CAPTURE(n + 1);
    CHECK((on_end[size_t(n)] - ref[size_t(n)]).norm() <= 1e-6 * ref[size_t(n)].norm());  // step 5: 0 before
  }
  for (int n = 5; n < 8; ++n) CHECK(on_end[size_t(n)].norm() == 0.0);  // at rest: the approach gate

  // The stop inside step 5 (t = 0.09): it carved 1 cm at 1 m/s, a mean of 0.5 m/s along +x.
  // The wedge's geometry is that of the previous steps to within the last centimetre, and
  // the FEE's velocity effect follows the direction, not the speed: the force is that of
  // step 4 to a few per cent (0 before, the script being at rest at t = 0.1).
  const std::vector<Vec3> inside = forces(stoppingCut(0.09));
  REQUIRE(inside.size() == 8);
  for (int n = 0; n < 4; ++n) CHECK((inside[size_t(n)] - ref[size_t(n)]).norm() <= 1e-6 * ref[size_t(n)].norm());
  MESSAGE("stop inside step 5: |F| " << inside[4].norm() << " N against " << ref[3].norm() << " N in step 4");
  CHECK(inside[4].norm() > 0.9 * ref[3].norm());
  CHECK(inside[4].norm() < 1.1 * ref[3].norm());
  for (int n = 5; n < 8; ++n) CHECK(inside[size_t(n)].norm() == 0.0);
}
