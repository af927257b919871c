// Slope estimation: the weighted total-least-squares line, its degenerate cases, the
// intersection with the tool line, the march itself, and inclined planes cut up and down the
// slope (src/cutting/slope_estimation.h).
#include <doctest/doctest.h>

#include <map>

#include <algorithm>
#include <cmath>
#include <set>

#include "cutting/cutting_scenario.h"
#include "cutting/slope_estimation.h"

using namespace terracut;
using namespace terracut::test;

namespace {
LineAccumulator line(double angle, const Vec2& through, int n, const Vec2& normal) {
  LineAccumulator acc;
  const Vec2 e(std::cos(angle), std::sin(angle));
  for (int i = 0; i < n; ++i) acc.add(through + (0.1 * i) * e, normal, std::exp(-0.1 * i));
  return acc;
}
}  // namespace

TEST_CASE("slope line fit: inclined, vertical both ways, one sample, none, isotropic") {
  for (double a_deg : {-45.0, -30.0, 0.0, 10.0, 20.0, 30.0, 60.0}) {
    const double a = deg(a_deg);
    const SlopeLine l = fitSlopeLine(line(a, Vec2(0.3, -0.2), 12, Vec2(-std::sin(a), std::cos(a))));
    CAPTURE(a_deg);
    CHECK(l.samples == 12);
    CHECK(std::abs(l.alpha - a) <= 1e-10 * std::max(std::abs(a), 1e-4));  // a = 0 included: 1e-14 rad
    CHECK(std::abs(Vec2(-l.direction.y(), l.direction.x()).dot(l.point - Vec2(0.3, -0.2))) < 1e-12);
  }
  // A vertical face with soil in +h (normals towards -h): alpha = +90 deg.
  SlopeLine v = fitSlopeLine(line(deg(90), Vec2(0.5, 0.0), 8, Vec2(-1, 0)));
  CHECK(v.alpha == doctest::Approx(deg(90)).scale(0).epsilon(1e-12));
  // Soil in -h (a face dropping away in front of the tool): -90 deg.
  v = fitSlopeLine(line(deg(90), Vec2(0.5, 0.0), 8, Vec2(1, 0)));
  CHECK(v.alpha == doctest::Approx(deg(-90)).scale(0).epsilon(1e-12));
  // One sample: horizontal through it.
  LineAccumulator one;
  one.add(Vec2(0.2, 0.4), Vec2(0, 1), 0.7);
  const SlopeLine o = fitSlopeLine(one);
  CHECK(o.samples == 1);
  CHECK(o.alpha == 0.0);
  CHECK((o.point - Vec2(0.2, 0.4)).norm() < 1e-15);
  CHECK(fitSlopeLine(LineAccumulator()).samples == 0);
  // Samples whose edge factors are all 0 (weight 0, rank > 0) are no line, not the default
  // line through the origin.
  LineAccumulator edge;
  edge.add(Vec2(0.3, -0.4), Vec2(0, 1), 0.0, 0.8);
  edge.add(Vec2(0.5, -0.4), Vec2(0, 1), 0.0, 0.7);
  CHECK(fitSlopeLine(edge).samples == 0);
  // Four points on a square: no preferred direction, the horizontal axis, never NaN.
  LineAccumulator sq;
  for (const Vec2& p : {Vec2(0, 0), Vec2(1, 0), Vec2(0, 1), Vec2(1, 1)}) sq.add(p, Vec2(0, 1), 1.0);
  const SlopeLine s = fitSlopeLine(sq);
  CHECK(std::isfinite(s.alpha));
  CHECK(s.alpha == 0.0);
  // Weights: a far sample of weight e^-6 barely moves the line.
  LineAccumulator w = line(0.0, Vec2(0, 0), 10, Vec2(0, 1));
  LineAccumulator u = w;
  w.add(Vec2(3.0, 1.0), Vec2(0, 1), std::exp(-6.0));
  u.add(Vec2(3.0, 1.0), Vec2(0, 1), 1.0);
  CHECK(std::abs(fitSlopeLine(w).alpha) > 0.0);
  CHECK(std::abs(fitSlopeLine(w).alpha) < 0.1 * std::abs(fitSlopeLine(u).alpha));
}

TEST_CASE("intersection with the tool line: rho, d, submerged length, degenerate cases") {
  SlopeOptions opt;
  const Vec2 b = toolLineUp(0.0, deg(60));  // tool leaning back at 60 deg
  const Vec2 tool_point(0.0, -0.5);          // the tip
  LineAccumulator flat = line(0.0, Vec2(0.2, 0.0), 10, Vec2(0, 1));
  SliceGeometry g = intersectToolLine(fitSlopeLine(flat), tool_point, b, 0.0, 1.0, 0.05, opt);
  CHECK(g.active);
  CHECK(std::abs(g.alpha) < 1e-12);
  CHECK(g.rho == doctest::Approx(deg(60)).scale(0).epsilon(1e-12));
  CHECK(g.depth == doctest::Approx(0.5).scale(0).epsilon(1e-12));
  CHECK(g.submerged_length == doctest::Approx(0.5 / std::sin(deg(60))).scale(0).epsilon(1e-12));
  CHECK(g.contact_length == doctest::Approx(g.submerged_length).scale(0));
  CHECK(std::abs(g.intersection.y()) < 1e-12);
  // Buried: P_t ends 0.2 m below the surface (more than 2 dx): contact to the top only.
  g = intersectToolLine(fitSlopeLine(flat), tool_point, b, 0.0, 0.3, 0.05, opt);
  CHECK(g.active);
  CHECK(g.depth == doctest::Approx(0.5).scale(0));
  CHECK(g.contact_length == doctest::Approx(0.3).scale(0));
  // Tip above L: inactive, d = 0, never negative.
  g = intersectToolLine(fitSlopeLine(line(0.0, Vec2(0.2, -0.7), 10, Vec2(0, 1))), tool_point, b, 0.0, 1.0, 0.05, opt);
  CHECK_FALSE(g.active);
  CHECK(g.depth == 0.0);
  // L parallel to the tool line: the level of the nearest sample, flagged.
  const double a_par = deg(120);  // the tool line's inclination seen from +h
  LineAccumulator par = line(a_par, Vec2(0.4, 0.0), 10, Vec2(-std::sin(a_par), std::cos(a_par)));
  g = intersectToolLine(fitSlopeLine(par), tool_point, b, 0.0, 1.0, 0.05, opt);
  CHECK(g.parallel);
  CHECK(std::isfinite(g.depth));
  CHECK(std::isfinite(g.rho));
  // A vertical face (alpha 90) is clamped to 80 deg about the intersection: rho = 80 + 60.
  LineAccumulator wall = line(deg(90), Vec2(-0.2, -0.6), 10, Vec2(-1, 0));
  g = intersectToolLine(fitSlopeLine(wall), tool_point, b, 0.0, 1.0, 0.05, opt);
  CHECK(g.clamped);
  CHECK(g.alpha_raw == doctest::Approx(deg(90)).scale(0));
  CHECK(g.alpha == doctest::Approx(deg(80)).scale(0));
  CHECK(g.rho == doctest::Approx(deg(140)).scale(0).epsilon(1e-9));
  CHECK(g.active);
  // The crossing of the wall x = -0.2 with the tool line: t = 0.2 / 0.5 = 0.4 above the tip.
  CHECK(g.submerged_length == doctest::Approx(0.4).scale(0).epsilon(1e-12));
  // rho's 1e-9 relative tolerance (2.4e-9 rad) reaches d = l sin(rho) as |cot rho| 2.4e-9 = 2.9e-9.
  CHECK(g.depth == doctest::Approx(0.4 * std::sin(deg(140))).scale(0).epsilon(3e-9));
}

namespace {
struct InclinedCase {
  CuttingResult result;
  double expected_rho = 0.0;
  double expected_depth = 0.0;
};
/// Plate at 60 deg to the horizontal, tip 0.5 m (vertically) below an inclined plane, cutting
/// towards +x (up the slope for slope > 0) or -x (down it).
InclinedCase cutInclined(double slope_deg, double heading) {
  const double dx = 0.05, rake = deg(60), D = 0.5, slope = deg(slope_deg);
  InclinedPlane terrain(slope, 0.0);
  PlateCut cut(terrain, Vec3(-2.2, -0.6, -1.6), Vec3(2.2, 0.6, 1.6), dx, 0.8, 2.0, 0.05);
  cut.place(platePose(rake, Vec3(0, 0, -D), heading));
  cut.move(Vec3(0.06 * heading, 0, 0.06 * heading * std::tan(slope)), 6);
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slope_march = 1.5;
  CuttingModel model(soil, cfg, *cut.tool);
  InclinedCase c;
  c.result = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(heading, 0, 0)));
  const double alpha = heading * slope;  // rising away from the tool: + up the slope
  c.expected_rho = rake + alpha;
  c.expected_depth = D * std::cos(slope);
  return c;
}
}  // namespace

TEST_CASE("inclined planes at 10, 20, 30 deg, cut up and down the slope: alpha within 1 deg") {
  for (double slope_deg : {10.0, 20.0, 30.0}) {
    for (double heading : {1.0, -1.0}) {
      const InclinedCase c = cutInclined(slope_deg, heading);
      CAPTURE(slope_deg);
      CAPTURE(heading);
      REQUIRE(c.result.slices_active >= 6);
      for (const SliceRecord& s : c.result.slices) {
        if (!s.active) continue;
        CAPTURE(s.index);
        CHECK(std::abs(s.alpha - heading * deg(slope_deg)) < deg(1.0));
        CHECK(std::abs(s.rho - c.expected_rho) < deg(1.0));
        CHECK(std::abs(s.depth - c.expected_depth) < 0.05 / 4);
      }
    }
  }
}

TEST_CASE("march: samples stay in their slice window, in front of and near the tool, cells are shared") {
  const double dx = 0.05;
  // The grid's y lattice with the slice boundaries (every 0.1 m from the plate's edge at
  // y = -0.6) on its vertex planes (offset 0), or through its cell centres (offset dx / 2).
  for (const double offset : {0.0, 0.5 * dx}) {
    CAPTURE(offset);
    auto terrain = makePlaneTerrain(0.013);
    PlateCut cut(*terrain, Vec3(-1.6, -0.6 - offset, -1.0), Vec3(1.8, 0.6 + offset, 0.4), dx, 0.6, 1.2, 0.05);
    cut.place(platePose(deg(60), Vec3(0, 0, -0.4)));
    cut.move(Vec3(0.05, 0, 0), 5);
    const Vec3 n = cut.pose.dirToWorld(Vec3::UnitZ());
    const SlicingFrame f = makeSlicingFrame(cut.pose.position, n, cut.pose, Vec3(0, 0, -9.81), 0.1, cut.last.removed);
    SlopeOptions opt;
    opt.march = 1.0;
    SlopeEstimator est(*cut.grid, f, opt);
    est.seed(cut.last.removed);
    CHECK(est.seedCount() > 0);
    long used = 0;
    std::map<int, int> slices_of;  // sample id -> the slices that used it
    for (int k = f.index_min; k <= f.index_max; ++k) {
      std::vector<int> ids;
      const SlopeLine l = est.estimate(k, &ids);
      for (int id : ids) ++slices_of[id];
      CAPTURE(k);
      CHECK(l.samples == int(ids.size()));
      CHECK(l.samples > 10);
      CHECK(std::abs(l.alpha) < 1e-9);
      CHECK(std::abs(f.to3D(k, l.point).z() - 0.013) < 1e-6);  // MC crossings of a plane are exact
      for (int id : ids) {
        const SurfaceSample& s = est.sample(id);
        CHECK(std::abs(f.sCoordinate(s.position) - f.midS(k)) < 0.05 + 0.025 + 0.5 * dx);
        CHECK(s.distance > 0.0);
        CHECK(s.distance < opt.march + dx);
        CHECK(std::abs(s.position.z() - 0.013) < 1e-6);
      }
      // The fit weighs each sample exp(-distance / decay) (opt.decay, 0.5 m) times its edge
      // factors (docs/slope_estimation.md section 5; the fixed window has no far fade): a ramp
      // from 0 at the sample margin (0.5 dx |n|_1 + dx from the tool plane) to 1 one cell
      // beyond, and the share of the cell's width (dx along w) inside the slice's strip, both
      // taken at the cell's centre. Recomputed here from the visited samples themselves.
      const double margin = 0.5 * dx * n.lpNorm<1>() + dx;
      double w_sum = 0.0, wh_sum = 0.0;
      for (int id : ids) {
        const SurfaceSample& s = est.sample(id);
        const Vec3 o = cut.grid->origin();
        const Vec3 centre = o + dx * (((s.position - o) / dx).array().floor() + 0.5).matrix();
        const double ramp = std::clamp((f.planeDistance(centre) - margin) / dx, 0.0, 1.0);
        const double cs = f.sCoordinate(centre), half = 0.5 * f.slice_width;
        const double share = std::max(0.0, std::min(cs + 0.5 * dx, f.midS(k) + half) -
                                                std::max(cs - 0.5 * dx, f.midS(k) - half)) / dx;
        const double w = std::exp(-s.distance / opt.decay) * ramp * share;
        w_sum += w;
        wh_sum += w * (s.position - f.midOrigin(k)).dot(f.h_axis);
      }
      CHECK(std::abs(l.weight_sum - w_sum) <= 1e-12 * w_sum);
      CHECK(std::abs(l.point.x() - wh_sum / w_sum) <= 1e-9);
      used += long(ids.size());
    }
    // A sample used by two slices is computed once. A cell belongs to a slice's strip when its
    // centre lies within w_s / 2 + dx / 2 of the slice's mid-plane, less 1e-9 dx (a cell half-way
    // into the slice's width belongs to it; one that only touches the width with a face does
    // not): with the boundaries on vertex planes every cell lies in one slice, with them through
    // cell centres each boundary column lies in both slices beside it.
    CHECK(est.samplesComputed() == long(slices_of.size()));
    int shared = 0, most = 0;
    for (const auto& [id, count] : slices_of) {
      shared += count > 1;
      most = std::max(most, count);
    }
    if (offset == 0.0) {
      CHECK(most == 1);
      CHECK(est.samplesComputed() == used);
    } else {
      CHECK(most == 2);
      CHECK(shared > 0);
      CHECK(est.samplesComputed() < used);
    }
  }
}
