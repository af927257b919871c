// Slicing: width axis (and its fallback), slice frame, stable indices, clipped widths, the
// per-slice tool points and velocities (src/cutting/slicing.h).
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "cutting/cutting_scenario.h"
#include "core/error.h"
#include "cutting/slicing.h"

using namespace terracut;
using namespace terracut::test;

namespace {
const Vec3 kG(0, 0, -9.81);

RemovedSample pt(const Vec3& tool_point) {
  RemovedSample r;
  r.vertex = Vec3i::Zero();
  r.value = -0.05f;  // soil after the carve
  r.position = tool_point;
  r.tool_point = tool_point;
  r.volume = 1e-6;
  return r;
}
}  // namespace

TEST_CASE("width axis: w = normalize(n x g), rotated with the tool heading") {
  for (double heading_deg : {0.0, 30.0, 90.0, 200.0}) {
    const double h = deg(heading_deg);
    const Vec3 n(0.866 * std::cos(h), 0.866 * std::sin(h), 0.5);
    bool fallback = true;
    const Vec3 w = slicingWidthAxis(n, kG, Vec3(0, 1, 0), &fallback);
    CAPTURE(heading_deg);
    CHECK_FALSE(fallback);
    CHECK(w.norm() == doctest::Approx(1.0).scale(0).epsilon(1e-14));
    // n x g for g = -z: (-n_y, n_x, 0) * 9.81, normalised: the horizontal perpendicular of n.
    // Components of a unit vector (0 at some headings): absolute 1e-12.
    CHECK(std::abs(w.x() + std::sin(h)) <= 1e-12);
    CHECK(std::abs(w.y() - std::cos(h)) <= 1e-12);
    CHECK(std::abs(w.z()) < 1e-15);
  }
}

TEST_CASE("width axis fallback: a tool face (nearly) parallel to the ground uses the pose width axis") {
  const Vec3 pose_w = Vec3(1, 1, 0.2).normalized();
  for (const Vec3& n : {Vec3(0, 0, 1), Vec3(0, 0, -1), Vec3(std::sin(deg(0.5)), 0, std::cos(deg(0.5)))}) {
    bool fallback = false;
    const Vec3 w = slicingWidthAxis(n, kG, pose_w, &fallback);
    CHECK(fallback);
    CHECK(w.norm() == doctest::Approx(1.0).scale(0));
    CHECK(std::abs(w.z()) < 1e-12);  // in the horizontal plane: the slicing plane contains g
    CHECK(w.x() == doctest::Approx(std::sqrt(0.5)).scale(0).epsilon(1e-12));
    CHECK(w.y() == doctest::Approx(std::sqrt(0.5)).scale(0).epsilon(1e-12));
  }
  // Just beyond the threshold (sin 2 deg > 0.02): the regular axis.
  bool fallback = true;
  const Vec3 w = slicingWidthAxis(Vec3(std::sin(deg(2.0)), 0, std::cos(deg(2.0))), kG, pose_w, &fallback);
  CHECK_FALSE(fallback);
  CHECK(w.y() == doctest::Approx(1.0).scale(0));
  CHECK_THROWS_AS(slicingWidthAxis(Vec3(1, 0, 0), Vec3::Zero(), pose_w), Error);
}

TEST_CASE("slice frame of a 60 deg plate: h, u, b and the tool line") {
  const Pose pose = platePose(deg(60), Vec3(0.3, 0.2, -0.5));
  const Vec3 n = pose.dirToWorld(Vec3::UnitZ());
  const std::vector<RemovedSample> removed = {pt(Vec3(0.3, -0.3, -0.5)), pt(Vec3(0.3, 0.7, -0.5))};
  const SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
  CHECK((f.width_axis - Vec3(0, 1, 0)).norm() < 1e-12);
  CHECK((f.up - Vec3(0, 0, 1)).norm() < 1e-15);
  CHECK((f.h_axis - Vec3(1, 0, 0)).norm() < 1e-12);
  CHECK((f.tool_up - Vec3(-0.5, 0, std::sqrt(0.75))).norm() < 1e-12);
  CHECK(std::abs(f.tool_up.dot(f.plane_normal)) < 1e-12);
  // The FEE's own i_b for (alpha = 0, rho = 60 deg) is this tool line in (h, u).
  CHECK((f.dirTo2D(f.tool_up) - toolLineUp(0.0, deg(60))).norm() < 1e-12);
  CHECK((f.dirTo2D(f.plane_normal) - toolFrontNormal(0.0, deg(60))).norm() < 1e-12);
  // 2D <-> 3D on the mid-plane.
  const Vec3 x(1.0, 0.25, -0.2);
  const int k = f.sliceIndex(f.sCoordinate(x));
  const Vec3 back = f.to3D(k, f.to2D(k, x));
  CHECK(std::abs(back.x() - x.x()) < 1e-12);
  CHECK(std::abs(back.z() - x.z()) < 1e-12);
  CHECK(std::abs(f.sCoordinate(back) - f.midS(k)) < 1e-12);
}

TEST_CASE("slice indices are floor(s / w_s) from the tool origin, widths clip to the submerged width") {
  const Pose pose = platePose(deg(90), Vec3(0, 0, -0.5));
  const Vec3 n = pose.dirToWorld(Vec3::UnitZ());
  SUBCASE("blade sides on slice boundaries: 10 full slices, no round-off strip") {
    std::vector<RemovedSample> removed;
    for (int i = 0; i <= 20; ++i) removed.push_back(pt(Vec3(0, -0.5 + 0.05 * i, -0.5 + 0.01 * (i % 3))));
    const SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
    CHECK(f.index_min == -5);
    CHECK(f.index_max == 4);
    double total = 0.0;
    for (int k = f.index_min; k <= f.index_max; ++k) {
      CHECK(f.overlapWidth(k) == doctest::Approx(0.1).scale(0).epsilon(1e-9));
      total += f.overlapWidth(k);
    }
    CHECK(total == doctest::Approx(1.0).scale(0).epsilon(1e-12));
  }
  SUBCASE("unaligned extent: edge slices count their overlap") {
    const std::vector<RemovedSample> removed = {pt(Vec3(0, -0.43, -0.5)), pt(Vec3(0, 0.37, -0.3))};
    const SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
    CHECK(f.index_min == -5);
    CHECK(f.index_max == 3);
    CHECK(f.overlapWidth(-5) == doctest::Approx(0.03).scale(0));
    CHECK(f.overlapWidth(3) == doctest::Approx(0.07).scale(0));
    double total = 0.0;
    for (int k = f.index_min; k <= f.index_max; ++k) total += f.overlapWidth(k);
    CHECK(total == doctest::Approx(0.8).scale(0).epsilon(1e-12));
  }
  SUBCASE("indices follow the tool: the same points relative to a moved tool keep their index") {
    const std::vector<RemovedSample> a = {pt(Vec3(0, -0.43, -0.5)), pt(Vec3(0, 0.37, -0.3))};
    Pose moved = pose;
    moved.position += Vec3(2.0, 0.0, 0.0);
    const std::vector<RemovedSample> b = {pt(Vec3(2.0, -0.43, -0.5)), pt(Vec3(2.0, 0.37, -0.3))};
    const SlicingFrame fa = makeSlicingFrame(pose.position, n, pose, kG, 0.1, a);
    const SlicingFrame fb = makeSlicingFrame(moved.position, n, moved, kG, 0.1, b);
    CHECK(fa.index_min == fb.index_min);
    CHECK(fa.index_max == fb.index_max);
  }
  CHECK_THROWS_AS(makeSlicingFrame(pose.position, n, pose, kG, 0.0, {}), Error);
  const SlicingFrame empty = makeSlicingFrame(pose.position, n, pose, kG, 0.1, {});
  CHECK(empty.count() == 0);
}

TEST_CASE("snapWidthToTool: an end of the P_t extent within reach of the tool's side moves to it") {
  const Pose pose = platePose(deg(90), Vec3(0, 0, -0.5));
  const Vec3 n = pose.dirToWorld(Vec3::UnitZ());
  const std::vector<RemovedSample> removed = {pt(Vec3(0, -0.43, -0.5)), pt(Vec3(0, 0.45, -0.3))};
  SUBCASE("both sides within reach: the tool's full width, the slice range grown to it") {
    SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
    snapWidthToTool(f, -0.5, 0.5, 0.075);
    CHECK(f.width_min == -0.5);
    CHECK(f.width_max == 0.5);
    CHECK(f.index_min == -5);
    CHECK(f.index_max == 4);  // the slice [0.4, 0.5) is now in, [0.5, 0.6) with no width is not
    double total = 0.0;
    for (int k = f.index_min; k <= f.index_max; ++k) total += f.overlapWidth(k);
    CHECK(total == doctest::Approx(1.0).scale(0).epsilon(1e-12));
  }
  SUBCASE("a side beyond reach stays at P_t (the tool goes on out of the soil)") {
    SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
    snapWidthToTool(f, -0.5, 2.0, 0.075);
    CHECK(f.width_min == -0.5);
    CHECK(f.width_max == doctest::Approx(0.45).scale(0).epsilon(1e-15));
    CHECK(f.index_max == 4);
  }
  SUBCASE("a side just beyond reach stays too") {
    SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
    snapWidthToTool(f, -0.51, 0.53, 0.075);  // 0.08 beyond both ends
    CHECK(f.width_min == doctest::Approx(-0.43).scale(0).epsilon(1e-15));
    CHECK(f.width_max == doctest::Approx(0.45).scale(0).epsilon(1e-15));
    CHECK(f.index_min == -5);
  }
  SUBCASE("a move of round-off size is not made, and opens no slice") {
    SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
    snapWidthToTool(f, -0.43 - 1e-8, 0.45 + 1e-8, 0.075);
    CHECK(f.width_min == doctest::Approx(-0.43).scale(0).epsilon(1e-15));
    CHECK(f.width_max == doctest::Approx(0.45).scale(0).epsilon(1e-15));
  }
  SUBCASE("an empty frame is left alone") {
    SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, {});
    snapWidthToTool(f, -0.5, 0.5, 0.075);
    CHECK(f.count() == 0);
  }
}

TEST_CASE("tool plane refit: a vertex on the tool's surface (|o| at round-off) does not tilt the plane") {
  // 121 P_t on the plane through 0 with normal n (60 deg plate), each vertex 0.03 m in front
  // of its point (o = vertex - P_t along n), plus one vertex on the plate's side face 0.03 m
  // behind the front face whose o is round-off (1e-17 m, here along x, which passes the
  // 45 deg test): it says nothing about which face pushes it and must not enter the fit.
  const Vec3 n = Vec3(std::sqrt(3.0) / 2.0, 0.0, 0.5);
  const Vec3 w(0, 1, 0), b = w.cross(n);
  std::vector<RemovedSample> removed;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j) {
      RemovedSample r = pt(0.5 * i * w + 0.1 * j * b);
      r.position = r.tool_point + 0.03 * n;
      removed.push_back(r);
    }
  RemovedSample side = pt(2.5 * w - 0.03 * n);
  side.position = side.tool_point + Vec3(1e-17, 0.0, 0.0);
  removed.push_back(side);
  Vec3 point = Vec3::Zero(), normal = Vec3::Zero();
  REQUIRE(refineToolPlane(removed, 0.05, Vec3(0.866, 0, 0.5), point, normal));
  CHECK((normal - n).norm() < 1e-12);
  CHECK(std::abs(point.dot(n)) < 1e-12);
}

TEST_CASE("tool points per slice: tip and top along the tool line") {
  const Pose pose = platePose(deg(90), Vec3(0, 0, -0.5));
  const Vec3 n = pose.dirToWorld(Vec3::UnitZ());
  const std::vector<RemovedSample> removed = {pt(Vec3(0, 0.05, -0.5)), pt(Vec3(0, 0.02, -0.1)),
                                              pt(Vec3(0, 0.15, -0.45)), pt(Vec3(0, 0.12, 0.0)),
                                              pt(Vec3(0, 0.18, -0.2))};
  const SlicingFrame f = makeSlicingFrame(pose.position, n, pose, kG, 0.1, removed);
  REQUIRE(f.count() == 2);
  const std::vector<SliceToolPoints> p = sliceToolPoints(f, removed);
  CHECK(p[0].count == 2);
  CHECK(std::abs(p[0].tip_t) < 1e-12);
  CHECK(p[0].top_t == doctest::Approx(0.4).scale(0));
  CHECK(p[1].count == 3);
  CHECK(p[1].tip_t == doctest::Approx(0.05).scale(0));
  CHECK(p[1].top_t == doctest::Approx(0.5).scale(0));
}

TEST_CASE("tool points per slice: a vertex column on a slice boundary counts whole in both slices") {
  // A 60 deg plate at the origin, its fitted normal yawed by 1e-13 rad (the round-off of a
  // least-squares fit): s = y - 1e-13 x, so a column of P_t at y = 0.1 (the boundary of slices
  // 0 and 1 for w_s = 0.1) straddles it by ~1e-14 m along the tool line. Hand values: the
  // column runs from the edge (t = 0) to t = 0.5 m; both slices must see all of it. Before, floor(s / w_s)
  // gave slice 0 only the points with s < 0.1 (the upper half) and slice 1 the lower half, so
  // a slice's tip sat 0.25 m above the edge (in a run the tip walk of two cells then stopped
  // short: excavator_cut at dx 0.1 m had slices 0.19 m deep for 1.37 m).
  const Pose pose = platePose(deg(60), Vec3(0, 0, -0.5));
  const Vec3 n = pose.dirToWorld(Vec3::UnitZ());
  const Vec3 b = pose.dirToWorld(Vec3::UnitY());  // up the tool line
  const double yaw = 1e-13;
  const Vec3 n_fit(n.x() - yaw * n.y(), n.y() + yaw * n.x(), n.z());
  std::vector<RemovedSample> removed;
  // y = 0.1 - 1.25e-14: s from 0.1 - 1.25e-14 at the edge to 0.1 + 1.25e-14 at the top (x -0.25 m)
  for (int i = 0; i <= 10; ++i) removed.push_back(pt(pose.position + Vec3(0, 0.1 - 1.25e-14, 0) + 0.05 * i * b));
  // a point in each slice's middle, so that neither strip is empty
  removed.push_back(pt(pose.position + Vec3(0, 0.05, 0) + 0.2 * b));
  removed.push_back(pt(pose.position + Vec3(0, 0.15, 0) + 0.2 * b));
  const SlicingFrame f = makeSlicingFrame(pose.position, n_fit, pose, kG, 0.1, removed);
  REQUIRE(f.count() == 2);
  REQUIRE(f.index_min == 0);
  // the column does straddle the boundary (the test's premise)
  const double s_lo = f.sCoordinate(removed[0].tool_point), s_hi = f.sCoordinate(removed[10].tool_point);
  REQUIRE((s_lo - 0.1) * (s_hi - 0.1) < 0.0);
  for (double window : {0.0, 0.1}) {
    const std::vector<SliceToolPoints> p = sliceToolPoints(f, removed, window);
    for (int q = 0; q < 2; ++q) {
      CAPTURE(q);
      CAPTURE(window);
      CHECK(std::abs(p[size_t(q)].tip_t) < 1e-12);
      CHECK(p[size_t(q)].top_t == doctest::Approx(0.5).scale(0).epsilon(1e-12));
    }
  }
}

TEST_CASE("slice velocity: v + omega x r, projected on the slicing plane") {
  const Vec3 v(1.0, 0.3, -0.2), omega(0.1, -0.5, 0.7), origin(1, 2, 3), at(1.5, 2.2, 2.0);
  const Vec3 w = Vec3(0.2, 1.0, 0.0).normalized();
  const Vec3 got = sliceVelocity(v, omega, origin, at, w);
  const Vec3 full = v + omega.cross(at - origin);
  CHECK(std::abs(got.dot(w)) < 1e-14);
  CHECK((got - (full - full.dot(w) * w)).norm() < 1e-14);
}

TEST_CASE("frame coordinates from components equal those of the Vec3, bit for bit") {
  // The slope march forms cell centres per component (SlicingFrame::sCoordinate(x, y, z),
  // planeDistance(x, y, z)); a different rounding would move cells across the strips' bounds.
  std::mt19937_64 rng(1222);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int f = 0; f < 50; ++f) {
    SlicingFrame frame;
    frame.origin = Vec3(40 * uni(rng), 40 * uni(rng), 5 * uni(rng));
    frame.width_axis = Vec3(uni(rng), uni(rng), 0.3 * uni(rng)).normalized();
    frame.plane_point = Vec3(40 * uni(rng), 40 * uni(rng), 5 * uni(rng));
    frame.plane_normal = Vec3(uni(rng), uni(rng), uni(rng)).normalized();
    for (int n = 0; n < 2000; ++n) {
      const double x = 50 * uni(rng), y = 50 * uni(rng), z = 0.05 * std::floor(100 * uni(rng)) + 0.025;
      const double s1 = frame.sCoordinate(Vec3(x, y, z)), s2 = frame.sCoordinate(x, y, z);
      const double d1 = frame.planeDistance(Vec3(x, y, z)), d2 = frame.planeDistance(x, y, z);
      REQUIRE(std::memcmp(&s1, &s2, sizeof(double)) == 0);
      REQUIRE(std::memcmp(&d1, &d2, sizeof(double)) == 0);
    }
  }
}
