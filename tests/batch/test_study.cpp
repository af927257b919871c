// Study arithmetic (src/batch/study.h) against hand-computed values: the fitted order of an
// exact power law, the Pareto front of a hand-made point set, relative RMS errors, and the
// analytic flat cut against Rankine's passive wall and the swept rectangle.
#include <doctest/doctest.h>

#include <cmath>

#include "batch/study.h"
#include "core/error.h"

using namespace terracut;
using namespace terracut::batch;

namespace {
double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }
constexpr double kPi = 3.14159265358979323846;
}  // namespace

TEST_CASE("study: fitted order of err = C h^p is p") {
  const std::vector<double> h = {0.4, 0.2, 0.1, 0.05};
  for (double p : {1.0, 2.0, 0.5}) {
    std::vector<double> e;
    for (double x : h) e.push_back(3.0 * std::pow(x, p));
    CHECK(std::abs(fittedOrder(h, e) - p) < 1e-12);
  }
  CHECK(std::isnan(fittedOrder({0.1}, {0.01})));            // one point: no slope
  CHECK(std::isnan(fittedOrder({0.1, 0.2}, {0.0, 0.0})));   // zero errors are skipped
}

TEST_CASE("study: Pareto front of a hand-made set") {
  // (ms, err): A(1, 0.5) B(2, 0.2) C(3, 0.3) dominated by B, D(4, 0.1), E(2, 0.2) ties B.
  const std::vector<double> x = {1, 2, 3, 4, 2}, y = {0.5, 0.2, 0.3, 0.1, 0.2};
  CHECK(paretoFront(x, y) == std::vector<size_t>{0, 1, 3, 4});
}

TEST_CASE("study: relative errors of series") {
  RunSeries ref, run;
  ref.t = run.t = {0.0, 1.0, 2.0, 3.0};
  ref.normal = {10, 10, 10, 10};
  run.normal = {11, 9, 11, 9};                 // RMS of the difference 1, RMS of ref 10
  ref.removed = {0, 1, 2, 4};
  run.removed = {0, 1, 2, 5};                  // last step 5 against 4
  CHECK(rel(metricError("normal_rms", run, ref), 0.1) < 1e-12);
  CHECK(rel(metricError("normal_peak", run, ref), 0.1) < 1e-12);
  CHECK(rel(metricError("removed_volume", run, ref), 0.25) < 1e-12);
  // A reference on another time grid is interpolated: ref 2t sampled at t = 0.5, 1.5.
  RunSeries fine, coarse;
  fine.t = {0, 1, 2};
  fine.normal = {0, 2, 4};
  coarse.t = {0.5, 1.5};
  coarse.normal = {1, 3};
  CHECK(metricError("normal_rms", coarse, fine) < 1e-12);
  ref.surcharge = {0, 0, 0, 0};
  run.surcharge = {1, 1, 1, 1};
  CHECK(std::isnan(metricError("surcharge_rms", run, ref)));  // no reference value: undefined
}

TEST_CASE("study: analytic flat cut = Rankine passive wall and the swept rectangle") {
  // Vertical (rho = 90 deg) smooth (delta = 0) cohesionless wall at depth d: the FEE wedge is
  // Rankine's, normal force per width 0.5 gamma d^2 Kp, Kp = tan^2(45 + phi/2). The plate's
  // section below the ground is thickness x d; moved by L it sweeps d (t + L) per width.
  Scene sc;
  sc.terrain.type = TerrainType::Plane;
  sc.terrain.height = 0.2;
  sc.tool.shape.shape = PlateShape{2.0, 1.5, 0.05};
  sc.tool.pose.position = Vec3(0, 0, 0.2 - 0.4);  // d = 0.4 m
  sc.tool.pose.normal = Vec3(1, 0, 0);
  sc.tool.pose.width_axis = Vec3(0, 1, 0);
  sc.tool.motion.type = MotionType::Linear;
  sc.tool.motion.velocity = Vec3(0.5, 0, 0);
  sc.particles.enabled = false;
  sc.soil.phi = 30.0 * kPi / 180.0;
  sc.soil.delta = 0.0;
  sc.soil.c = 0.0;
  sc.soil.ca = 0.0;
  const RunSeries a = analyticFlatCut(sc, {0.0, 2.0});
  const double Kp = std::pow(std::tan(kPi / 4 + sc.soil.phi / 2), 2);
  CHECK(rel(a.normal[0], 2.0 * 0.5 * sc.soil.gamma * 0.4 * 0.4 * Kp) < 1e-9);
  CHECK(std::abs(a.tangential[0]) < 1e-6 * a.normal[0]);
  CHECK(rel(a.rho_deg[0], 90.0) < 1e-12);
  CHECK(rel(a.depth[0], 0.4) < 1e-12);
  CHECK(rel(a.removed[0], 2.0 * 0.4 * 0.05) < 1e-12);
  CHECK(rel(a.removed[1], 2.0 * 0.4 * (0.05 + 0.5 * 2.0)) < 1e-12);
  // Unfit scenes are refused with the reason.
  sc.terrain.type = TerrainType::Dome;
  CHECK_THROWS_WITH_AS(analyticFlatCut(sc, {0.0}), doctest::Contains("terrain.type"), Error);
}
