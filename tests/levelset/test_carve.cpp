#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/lanes.h"
#include "levelset/carve.h"
#include "levelset/carve_helpers.h"
#include "levelset/obj_tool.h"

using namespace terracut;
using namespace terracut::testing;

namespace {

// A plate (the tool frame of docs/model.md section 10) at 60 deg to flat ground z = h, its edge at `depth` below the ground,
// translated by L along +x in steps of `step` [m].
struct Cut {
  double dx = 0.05;
  double h = 0.013;          ///< ground height, off the vertex layers on purpose [m]
  double width = 1.0, length = 1.0, thickness = 0.05;
  double depth = 0.3;        ///< edge origin below the ground [m]
  double L = 1.0;            ///< travel [m]
  double step = 1.0 / 60.0;  ///< travel per carve() call [m]
  double y0 = 0.02;          ///< plate centre, off the vertex columns [m]
  VolumeEstimator estimator = VolumeEstimator::Centered;
  bool redistance = true;
};

struct Outcome {
  double removed = 0.0;    ///< sum of dV over all steps [m^3]
  double before = 0.0, after = 0.0;  ///< soil volume by summing vertexVolume [m^3]
  double expected = 0.0;   ///< analytic swept volume [m^3]
  double area_change = 0.0;  ///< analytic change of the soil surface area [m^2]
  CarveResult last;
  int steps = 0;
};

const Vec3 kNormal = Vec3(0.866, 0.0, 0.5).normalized();

Pose platePose(const Cut& c, double x) {
  Pose p;
  p.rotation = toolFrame(kNormal, Vec3::UnitY());
  p.position = Vec3(x, c.y0, c.h - c.depth);
  return p;
}

/// `tool`: another tool in the plate's place (the expectation is still the plate's).
Outcome runCut(const Cut& c, const ToolShape* tool = nullptr) {
  SparseGrid grid(Vec3(-0.8, -0.75, -0.8), Vec3(c.L + 0.5, 0.75, 0.3), c.dx);
  fillFlat(grid, c.h);
  auto own = makePlateTool(c.width, c.length, c.thickness);
  const ToolShape* plate = tool ? tool : own.get();
  CarveOptions opt;
  opt.estimator = c.estimator;
  opt.redistance = c.redistance;
  Outcome o;
  o.before = sumVolume(grid, c.estimator);
  o.steps = int(std::lround(c.L / c.step));
  for (int s = 0; s < o.steps; ++s) {
    const double x0 = c.L * s / o.steps, x1 = c.L * (s + 1) / o.steps;
    o.last = carve(grid, *plate, platePose(c, x0), platePose(c, x1), opt);
    o.removed += o.last.removed_volume;
  }
  o.after = sumVolume(grid, c.estimator);
  const Vec2 n2(kNormal.x(), kNormal.z());
  const Poly swept = sweptSection(0.0, c.h - c.depth, n2, c.length, c.thickness, c.L, c.h);
  o.expected = c.width * area(swept);
  // Top opening (the hull's edge on z = h) leaves, floor + ends + two side walls appear.
  double top = 0.0;
  for (size_t i = 0; i < swept.size(); ++i) {
    const Vec2& a = swept[i];
    const Vec2& b = swept[(i + 1) % swept.size()];
    if (std::abs(a.y() - c.h) < 1e-12 && std::abs(b.y() - c.h) < 1e-12) top += (b - a).norm();
  }
  o.area_change = c.width * (perimeter(swept) - 2.0 * top) + 2.0 * area(swept);
  return o;
}

/// Every field of two carve results equal, the removed samples in order (vertex, dV, s_t).
void checkSameResult(const CarveResult& y, const CarveResult& x) {
  CHECK(y.removed_volume == x.removed_volume);
  CHECK(y.substeps == x.substeps);
  CHECK(y.vertices_visited == x.vertices_visited);
  CHECK(y.vertices_changed == x.vertices_changed);
  REQUIRE(y.removed.size() == x.removed.size());
  long differ = 0;
  for (size_t n = 0; n < x.removed.size(); ++n) {
    differ += x.removed[n].vertex != y.removed[n].vertex || x.removed[n].volume != y.removed[n].volume ||
              x.removed[n].tool_point != y.removed[n].tool_point || x.removed[n].value != y.removed[n].value;
  }
  CHECK(differ == 0);
}

/// The cube [-0.2, 0.2]^3 as a mesh tool, read from an OBJ file written to `path` (removed after).
std::unique_ptr<ToolShape> cubeMeshTool(const std::string& path) {
  return objTool(path,
                 "v -0.2 -0.2 -0.2\nv 0.2 -0.2 -0.2\nv -0.2 0.2 -0.2\nv 0.2 0.2 -0.2\n"
                 "v -0.2 -0.2 0.2\nv 0.2 -0.2 0.2\nv -0.2 0.2 0.2\nv 0.2 0.2 0.2\n"
                 "f 1 5 7 3\nf 2 4 8 6\nf 1 2 6 5\nf 3 7 8 4\nf 1 3 4 2\nf 5 6 8 7\n");
}

}  // namespace

TEST_CASE("analytic swept section: hull area = insertion section + L x lowest depth") {
  const Cut c;
  const Vec2 n2(kNormal.x(), kNormal.z());
  const Poly start = clipBelow(plateSection(0.0, c.h - c.depth, n2, c.length, c.thickness), c.h);
  const double lowest = c.depth + c.thickness * n2.y();  // back edge sits t n_z lower
  const Poly swept = sweptSection(0.0, c.h - c.depth, n2, c.length, c.thickness, c.L, c.h);
  CHECK(area(swept) == doctest::Approx(area(start) + c.L * lowest).scale(0).epsilon(1e-12));
  // Submerged section of a thin inclined slab: thickness x submerged length along the plate.
  CHECK(area(start) == doctest::Approx(c.thickness * (c.depth + 0.5 * c.thickness * n2.y()) / n2.x()).scale(0)
                           .epsilon(1e-12));
}

TEST_CASE("centred estimator: a 5 cm plate removes its swept volume within 1%") {
  const Outcome o = runCut(Cut{});
  INFO("removed " << o.removed << " expected " << o.expected);
  CHECK(std::abs(o.removed / o.expected - 1.0) < 0.01);
  CHECK(o.last.substeps == 2);
  CHECK(o.last.vertices_changed > 0);
}

TEST_CASE("centred estimator: a 1 cm plate (thinner than dx) removes its swept volume within 1%") {
  Cut c;
  c.thickness = 0.01;
  const Outcome o = runCut(c);
  INFO("removed " << o.removed << " expected " << o.expected);
  CHECK(std::abs(o.removed / o.expected - 1.0) < 0.01);
  // The sub-step is capped at half the thickness so that no vertex is stepped over.
  CHECK(o.last.substeps == 4);
  // Without re-distancing the trench keeps phantom soil (f ~ t/2 inside it): the error is large.
  c.redistance = false;
  const Outcome raw = runCut(c);
  INFO("without re-distancing " << raw.removed);
  CHECK(raw.removed < 0.8 * o.expected);
}

TEST_CASE("a mesh tool of 1 cm plates in a 0.6 m box removes what its 1 cm lip sweeps, at any step length") {
  // experiments/hard/assets/thin_walled_tool.obj: the 1 m x 1 m x 1 cm plate of the test above
  // plus a top plate reaching 0.6 m back, which stays above the ground here. Sub-steps sized by
  // its box (0.6 m) instead of its walls (ToolShape::thinnest) let the lip pass vertices
  // without containing them once a sub-step exceeds 1 cm (1 dx per step: 4 sub-steps of 1.25 cm).
  auto mesh = makeMeshTool(std::string(TERRACUT_SOURCE_DIR) + "/experiments/hard/assets/thin_walled_tool.obj");
  CHECK(mesh->thinnest() == doctest::Approx(0.01).scale(0).epsilon(1e-9));
  for (double step : {1.0 / 60.0, 0.05, 0.2}) {
    CAPTURE(step);
    Cut c;
    c.thickness = 0.01;
    c.step = step;
    const Outcome plate = runCut(c);
    const Outcome o = runCut(c, mesh.get());
    INFO("removed " << o.removed << " plate " << plate.removed << " expected " << o.expected);
    CHECK(o.last.substeps == plate.last.substeps);
    CHECK(std::abs(o.removed / o.expected - 1.0) < 0.01);
    CHECK(std::abs(o.removed / plate.removed - 1.0) < 1e-3);
  }
}

TEST_CASE("an L-shaped tool of 1 cm plates removes the same volume at 0.2 dx and 0.05 dx per step") {
  // The 1 cm cutting plate plus a 1 cm floor reaching 0.6 m back from the edge (box 1 x 1 x
  // 0.6 m), which sweeps sideways through the soil below the cut. Sub-steps sized by its box
  // took one sub-step of 0.2 dx per step, and the floor passed vertices without containing
  // them: 6.4 % less removed than at 0.05 dx per step.
  auto tool = objTool("/tmp/terracut_test_carve_l_tool.obj",
                      "v -0.5 0 0\nv -0.5 1 0\nv -0.5 1 -0.01\nv -0.5 0.01 -0.01\nv -0.5 0.01 -0.6\nv -0.5 0 -0.6\n"
                      "v 0.5 0 0\nv 0.5 1 0\nv 0.5 1 -0.01\nv 0.5 0.01 -0.01\nv 0.5 0.01 -0.6\nv 0.5 0 -0.6\n"
                      "f 4 1 2 3\nf 7 10 9 8\nf 6 1 4 5\nf 7 12 11 10\nf 1 7 8 2\nf 2 8 9 3\nf 3 9 10 4\n"
                      "f 4 10 11 5\nf 5 11 12 6\nf 6 12 7 1\n");
  CHECK(tool->thinnest() == doctest::Approx(0.01).scale(0).epsilon(1e-9));
  Cut c;
  c.dx = 0.1;
  c.thickness = 0.01;
  c.L = 0.4;
  c.step = 0.02;
  const Outcome coarse = runCut(c, tool.get());
  c.step = 0.005;
  const Outcome fine = runCut(c, tool.get());
  INFO("removed at 0.2 dx per step " << coarse.removed << ", at 0.05 dx " << fine.removed);
  CHECK(coarse.last.substeps >= 4);  // 0.02 m in sub-steps of at most half the 1 cm wall
  CHECK(fine.removed > coarse.expected);  // the floor's sweep comes on top of the lip's
  CHECK(std::abs(coarse.removed / fine.removed - 1.0) < 2e-3);
}

TEST_CASE("removed volume does not depend on the step length (0.2 dx, 1/60 m, 4 dx per step)") {
  Cut c;
  const double ref = runCut(c).removed;
  c.step = 0.2 * c.dx;
  const Outcome fine = runCut(c);
  c.step = 4.0 * c.dx;
  const Outcome coarse = runCut(c);
  CHECK(fine.steps == 100);
  CHECK(coarse.steps == 5);
  CHECK(coarse.last.substeps == 16);
  INFO("ref " << ref << " fine " << fine.removed << " coarse " << coarse.removed);
  CHECK(std::abs(fine.removed / ref - 1.0) < 0.005);
  CHECK(std::abs(coarse.removed / ref - 1.0) < 0.005);
  CHECK(std::abs(coarse.removed / fine.removed - 1.0) < 0.005);
}

TEST_CASE("volume budget: soil after + removed == soil before, both estimators") {
  for (VolumeEstimator e : {VolumeEstimator::Centered, VolumeEstimator::Paper}) {
    for (double t : {0.05, 0.01}) {
      Cut c;
      c.estimator = e;
      c.thickness = t;
      c.L = 0.5;
      const Outcome o = runCut(c);
      INFO("estimator " << int(e) << " thickness " << t);
      CHECK(o.removed > 0.0);
      CHECK(std::abs(o.after + o.removed - o.before) < 1e-9 * o.before);
    }
  }
}

TEST_CASE("paper estimator (Eq. 4): removed volume over-counts by about dx/2 x the new surface area") {
  Cut c;
  const Outcome centred = runCut(c);
  c.estimator = VolumeEstimator::Paper;
  const Outcome paper = runCut(c);
  const double bias = paper.removed - centred.removed;
  const double predicted = 0.5 * c.dx * paper.area_change;
  INFO("paper " << paper.removed << " centred " << centred.removed << " bias " << bias << " predicted "
                << predicted << " area change " << paper.area_change);
  CHECK(paper.area_change > 0.0);
  CHECK(bias > 0.0);
  CHECK(bias / predicted > 0.8);
  CHECK(bias / predicted < 1.2);
  // And it is a first-order error: several percent at this resolution.
  CHECK(paper.removed / paper.expected - 1.0 > 0.05);
}

TEST_CASE("removed samples: unique vertices in (i, j, k) order with tool points on the plate") {
  Cut c;
  c.L = 0.25;
  const Outcome o = runCut(c);
  const auto& r = o.last.removed;
  REQUIRE(r.size() > 10);
  auto plate = makePlateTool(c.width, c.length, c.thickness);
  const Pose end = platePose(c, c.L);
  double sum = 0.0;
  for (size_t a = 0; a < r.size(); ++a) {
    CHECK(r[a].volume > 0.0);
    sum += r[a].volume;
    if (a > 0) {
      const Vec3i& p = r[a - 1].vertex;
      const Vec3i& q = r[a].vertex;
      const bool ordered = p.x() < q.x() || (p.x() == q.x() && (p.y() < q.y() || (p.y() == q.y() && p.z() < q.z())));
      CHECK(ordered);
    }
    // s_t lies on the surface of the plate at one of this step's sub-step poses: within one
    // step's travel of the final pose's surface.
    const double d = plate->sdf(end.toLocal(r[a].tool_point), nullptr);
    CHECK(std::abs(d) < c.step + 1e-9);
  }
  CHECK(sum == doctest::Approx(o.last.removed_volume).scale(0).epsilon(1e-12));
}

TEST_CASE("removed samples carry their vertex's grid value after the carve, re-distancing included") {
  // A 1 cm plate (re-distancing rewrites the air vertices of its trench) and a 5 cm one.
  for (double thickness : {0.01, 0.05}) {
    CAPTURE(thickness);
    Cut c;
    c.thickness = thickness;
    SparseGrid grid(Vec3(-0.8, -0.75, -0.8), Vec3(1.5, 0.75, 0.3), c.dx);
    fillFlat(grid, c.h);
    auto plate = makePlateTool(c.width, c.length, c.thickness);
    int soil = 0, air = 0;
    for (int s = 0; s < 6; ++s) {
      const CarveResult r = carve(grid, *plate, platePose(c, 0.02 * s), platePose(c, 0.02 * (s + 1)), CarveOptions{});
      REQUIRE(!r.removed.empty());
      for (const RemovedSample& rs : r.removed) {
        CHECK(rs.value == grid.get(rs.vertex.x(), rs.vertex.y(), rs.vertex.z()));
        (rs.value < 0.0f ? soil : air) += 1;
      }
    }
    CHECK(soil > 0);  // vertices in front of the face, still soil
    CHECK(air > 0);   // vertices inside the swept plate, carved to air
  }
}

TEST_CASE("fitToolPlane recovers the 60 deg plate's normal and width") {
  Cut c;
  c.L = 0.5;
  c.depth = 0.5;  // the tip face's samples bias the plane by about t / (2 x submerged length)
  const Outcome o = runCut(c);
  const Vec3 g(0, 0, -9.81);
  const ToolPlaneFit fit = fitToolPlane(o.last.removed, g, kNormal, Vec3::UnitY());
  REQUIRE(fit.valid);
  CHECK(fit.count == int(o.last.removed.size()));
  INFO("normal " << fit.normal.transpose() << " width axis " << fit.width_axis.transpose());
  CHECK(std::acos(std::min(1.0, fit.normal.dot(kNormal))) < 0.015);
  CHECK(std::acos(std::min(1.0, fit.width_axis.dot(Vec3::UnitY()))) < 0.02);
  CHECK(fit.width_max - fit.width_min == doctest::Approx(c.width).scale(0).epsilon(0.01));
  // The centroid lies near the plate (within its thickness of the front-face plane).
  const Pose end = platePose(c, c.L);
  CHECK(std::abs((fit.point - end.position).dot(kNormal)) < c.thickness);
}

TEST_CASE("fitToolPlane degenerate cases") {
  const Vec3 g(0, 0, -9.81);
  const Vec3 nref = kNormal, wref = Vec3::UnitY();
  auto sample = [](const Vec3& p) {
    RemovedSample s;
    s.vertex = Vec3i::Zero();
    s.position = p;
    s.tool_point = p;
    s.volume = 1e-6;
    return s;
  };
  std::vector<RemovedSample> pts;
  CHECK_FALSE(fitToolPlane(pts, g, nref, wref).valid);
  pts = {sample(Vec3(0, 0, 0)), sample(Vec3(1, 0, 0))};
  CHECK_FALSE(fitToolPlane(pts, g, nref, wref).valid);
  pts = {sample(Vec3(1, 2, 3)), sample(Vec3(1, 2, 3)), sample(Vec3(1, 2, 3))};
  CHECK_FALSE(fitToolPlane(pts, g, nref, wref).valid);
  // Collinear along the tip edge (world y): the plane is undefined, the reference normal is kept.
  pts.clear();
  for (int i = 0; i < 5; ++i) pts.push_back(sample(Vec3(0.3, -0.5 + 0.25 * i, -0.2)));
  ToolPlaneFit f = fitToolPlane(pts, g, nref, wref);
  CHECK(f.valid);
  CHECK((f.normal - nref).norm() < 1e-12);
  CHECK((f.width_axis - wref).norm() < 1e-9);
  CHECK(f.width_min == doctest::Approx(-0.5).scale(0));
  CHECK(f.width_max == doctest::Approx(0.5).scale(0));
  CHECK(std::abs(f.point.y()) < 1e-12);
  // A horizontal plate (normal along -g): w falls back to the reference width, projected.
  pts.clear();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) pts.push_back(sample(Vec3(0.1 * i, 0.2 * j, 0.5)));
  f = fitToolPlane(pts, g, Vec3(0, 0.1, 1), Vec3(0.2, 1, 0.3));
  CHECK(f.valid);
  CHECK((f.normal - Vec3::UnitZ()).norm() < 1e-12);
  CHECK((f.width_axis - Vec3(0.2, 1, 0).normalized()).norm() < 1e-12);
  // Orientation follows the references.
  f = fitToolPlane(pts, g, Vec3(0, 0, -1), Vec3(0, -1, 0));
  CHECK((f.normal + Vec3::UnitZ()).norm() < 1e-12);
  CHECK(f.width_axis.y() < 0.0);
}

TEST_CASE("rotation: sub-steps bound the motion of the farthest corner") {
  SparseGrid grid(Vec3(-1, -1, -1), Vec3(1, 1, 0.5), 0.05);
  fillFlat(grid, 0.0);
  auto box = makeBoxTool(Vec3(-0.2, -0.2, -0.2), Vec3(0.2, 0.2, 0.2));
  Pose a, b;
  b.rotation = Quat(Eigen::AngleAxisd(0.5, Vec3::UnitZ()));
  CarveOptions opt;
  const CarveResult r = carve(grid, *box, a, b, opt);
  // theta r / (0.25 dx) with r = |(0.2, 0.2, 0.2)|.
  CHECK(r.substeps == int(std::ceil(0.5 * std::sqrt(3 * 0.04) / (0.25 * 0.05))));
  // The cube centred on the ground removes its lower half (rotation about z changes nothing):
  // the swept volume is the union of the rotated cubes' lower halves.
  CHECK(r.removed_volume > 0.4 * 0.4 * 0.2 * 0.99);
  opt.max_substep_fraction = 0.0;
  CHECK_THROWS_AS(carve(grid, *box, a, b, opt), Error);
}

TEST_CASE("a step that needs more than 32767 sub-steps is refused, naming the step's travel and the tool's thinnest wall") {
  SparseGrid grid(Vec3(-1, -1, -1), Vec3(1, 1, 0.5), 0.05);
  fillFlat(grid, 0.0);
  Pose a, b;
  b.position = Vec3(0.02, 0, 0);
  // 2 cm in sub-steps of half a 1e-7 m wall: 4 10^5 of them.
  auto foil = makePlateTool(1.0, 1.0, 1e-7);
  CHECK_THROWS_WITH_AS(carve(grid, *foil, a, b, CarveOptions{}),
                       doctest::Contains("half the tool's thinnest wall, 1e-07 m"), Error);
  // 3 km in one step, sub-steps of dx/4.
  b.position = Vec3(3000.0, 0, 0);
  auto plate = makePlateTool(1.0, 1.0, 0.05);
  CHECK_THROWS_WITH_AS(carve(grid, *plate, a, b, CarveOptions{}), doctest::Contains("moves 3000 m in one step"), Error);
  b.position = Vec3(0.02, 0, 0);
  // 2 cm in sub-steps of half a 1e-6 m wall: 40,000, beyond the 16 bits of a vertex's
  // sub-step index (accepted before, and read past the sub-step poses).
  CHECK_THROWS_WITH_AS(carve(grid, *makePlateTool(1.0, 1.0, 1e-6), a, b, CarveOptions{}),
                       doctest::Contains("more than 32767 sub-steps"), Error);
  // 2 cm in 32,000 sub-steps of half a 1.25e-6 m wall: accepted.
  CHECK(carve(grid, *makePlateTool(1.0, 1.0, 1.25e-6), a, b, CarveOptions{}).substeps == 32000);
  // 2 cm with a 1 mm plate: 40 sub-steps, accepted.
  CHECK(carve(grid, *makePlateTool(1.0, 1.0, 0.001), a, b, CarveOptions{}).substeps == 40);
}

TEST_CASE("mesh tools take the generic path and carve like the equivalent box") {
  auto mesh = cubeMeshTool("/tmp/terracut_test_carve_cube.obj");
  auto box = makeBoxTool(Vec3::Constant(-0.2), Vec3::Constant(0.2));
  Pose a, b;
  a.position = Vec3(-0.3, 0.013, 0.05);
  a.rotation = Quat(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()));
  b.position = Vec3(0.3, -0.02, -0.04);
  b.rotation = Quat(Eigen::AngleAxisd(0.5, Vec3(-1, 2, 1).normalized()));
  double removed[2];
  long changed[2];
  for (int m = 0; m < 2; ++m) {
    SparseGrid grid(Vec3(-1, -1, -1), Vec3(1, 1, 0.5), 0.05);
    fillFlat(grid, 0.0);
    const CarveResult r = carve(grid, m == 0 ? *box : *mesh, a, b, CarveOptions{});
    removed[m] = r.removed_volume;
    changed[m] = r.vertices_changed;
  }
  CHECK(removed[0] > 0.01);
  CHECK(removed[1] == doctest::Approx(removed[0]).scale(0).epsilon(1e-6));
  CHECK(changed[1] == changed[0]);
}

TEST_CASE("the carve does not depend on where the block borders fall (grids shifted by 1-7 cells)") {
  // dx a power of two and origins on its multiples: every vertex position is exact, so grids
  // whose origins differ by whole cells hold the same world vertices, with the block borders
  // (every SparseGrid::kBlock vertices) elsewhere. The re-distancing reads 3x3x3
  // neighbourhoods across block borders; the values must agree up to the round-off of the
  // tool's local coordinates (formed from another origin), far below a value's resolution.
  const double dx = 0.0625;
  Cut c;
  c.dx = dx;
  auto plate = makePlateTool(c.width, c.length, c.thickness);
  const Vec3 lo(-1.0, -1.0, -1.0), hi(1.5, 1.0, 0.5);
  auto cut = [&](SparseGrid& g) {
    fillFlat(g, c.h);
    double removed = 0.0;
    for (int s = 0; s < 20; ++s) {
      CarveOptions opt;
      opt.start_carved = s > 0;
      removed += carve(g, *plate, platePose(c, 0.03 * s), platePose(c, 0.03 * (s + 1)), opt).removed_volume;
    }
    return removed;
  };
  SparseGrid ref(lo, hi, dx);
  const double removed_ref = cut(ref);
  REQUIRE(removed_ref > 0.05);
  for (int shift : {1, 3, 5, 7}) {
    CAPTURE(shift);
    SparseGrid g(lo - Vec3::Constant(shift * dx), hi, dx);
    REQUIRE(g.dims() == ref.dims() + Vec3i::Constant(shift));
    const double removed = cut(g);
    CHECK(removed == doctest::Approx(removed_ref).scale(0).epsilon(1e-9));
    double worst = 0.0;
    long differ = 0;
    for (int k = 0; k < ref.dims().z(); ++k)
      for (int j = 0; j < ref.dims().y(); ++j)
        for (int i = 0; i < ref.dims().x(); ++i) {
          const double d = std::abs(double(g.get(i + shift, j + shift, k + shift)) - double(ref.get(i, j, k)));
          worst = std::max(worst, d);
          differ += d > 1e-6;
        }
    CHECK(differ == 0);
    CHECK(worst < 1e-6);
  }
}

TEST_CASE("the carve in two lanes leaves the same grid, versions and samples as one lane") {
  // With CarveOptions::lanes each lane carves, re-distances and samples its own block columns
  // (split along x or y near CarveOptions::split_point, lane 0 on the normal's negative side),
  // and the versions and the samples follow in the single pass's order (carve.cpp).
  // Everything the later phases read must come out bit for bit as from a single lane, for any
  // split: the values, each block's version and the grid's version (the slope cache and the
  // mesher compare them), the blocks changed, the dense block count, and the removed samples
  // in their order (the slope march's seeds follow it) with the removed volume.
  auto plate = makePlateTool(1.0, 1.0, 0.05);
  auto cube = makeBoxTool(Vec3::Constant(-0.2), Vec3::Constant(0.2));
  auto mesh_cube = cubeMeshTool("/tmp/terracut_test_carve_lanes_cube.obj");  // the CSG's path for mesh tools
  struct Run {
    SparseGrid grid{Vec3(-1.0, -1.0, -1.0), Vec3(1.5, 1.0, 0.5), 0.05};
    std::vector<CarveResult> results;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto run = [&](Lanes* lanes, const Vec3& split_point, const Vec3& split_normal, bool redistance) {
    Run r;
    fillFlat(r.grid, 0.013);
    Cut c;
    for (int s = 0; s < 12; ++s) {  // the plate sliding and then turning about y
      CarveOptions opt;
      opt.start_carved = s > 0;
      opt.redistance = redistance;
      opt.lanes = lanes;
      opt.split_point = split_point;
      opt.split_normal = split_normal;
      Pose a = platePose(c, 0.04 * s), b = platePose(c, 0.04 * (s + 1));
      if (s >= 6) b.rotation = Quat(Eigen::AngleAxisd(0.05 * (s - 5), Vec3::UnitY())) * b.rotation;
      if (s > 6) a.rotation = Quat(Eigen::AngleAxisd(0.05 * (s - 6), Vec3::UnitY())) * a.rotation;
      r.results.push_back(carve(r.grid, *plate, a, b, opt));
    }
    Pose a, b;  // a rotating cube through the cut's side, off the grid's axes
    a.position = Vec3(-0.3, 0.41, 0.05);
    a.rotation = Quat(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()));
    b.position = Vec3(0.3, -0.37, -0.04);
    b.rotation = Quat(Eigen::AngleAxisd(0.5, Vec3(-1, 2, 1).normalized()));
    CarveOptions opt;
    opt.redistance = redistance;
    opt.lanes = lanes;
    opt.split_point = split_point;
    opt.split_normal = split_normal;
    r.results.push_back(carve(r.grid, *cube, a, b, opt));
    a.position = Vec3(0.9, -0.45, 0.12);  // the mesh cube, through untouched ground
    b.position = Vec3(0.7, 0.35, -0.05);
    r.results.push_back(carve(r.grid, *mesh_cube, a, b, opt));
    return r;
  };
  Lanes two(2);
  for (const bool redistance : {true, false}) {
    CAPTURE(redistance);
    const Run ref = run(nullptr, Vec3::Constant(nan), Vec3::Constant(nan), redistance);
    std::vector<int32_t> ref_changed;
    REQUIRE(ref.grid.changedBlocksSince(0, ref_changed));
    // The splits: none (the region's middle along y), along y with lane 0 below and above, along
    // x both ways, and a plane outside every region (the middle again).
    const std::vector<std::pair<Vec3, Vec3>> splits = {
        {Vec3::Constant(nan), Vec3::Constant(nan)},   {Vec3(0.0, 0.02, 0.0), Vec3(0.0, 1.0, 0.0)},
        {Vec3(0.0, 0.02, 0.0), Vec3(0.1, -1.0, 0.0)}, {Vec3(-0.1, 0.0, 0.0), Vec3(1.0, 0.2, 0.3)},
        {Vec3(0.3, 0.0, 0.0), Vec3(-1.0, 0.0, 0.0)},  {Vec3(0.0, 30.0, 0.0), Vec3(0.0, 1.0, 0.0)}};
    for (size_t c = 0; c < splits.size(); ++c) {
      CAPTURE(c);
      const Run split = run(&two, splits[c].first, splits[c].second, redistance);
      REQUIRE(ref.results.size() == split.results.size());
      for (size_t s = 0; s < ref.results.size(); ++s) {
        CAPTURE(s);
        const CarveResult &x = ref.results[s], &y = split.results[s];
        REQUIRE(x.removed.size() > 50);
        checkSameResult(y, x);
      }
      CHECK(split.grid.version() == ref.grid.version());
      CHECK(split.grid.denseBlockCount() == ref.grid.denseBlockCount());
      std::vector<int32_t> changed;
      REQUIRE(split.grid.changedBlocksSince(0, changed));
      CHECK(changed == ref_changed);
      long values = 0, versions = 0;
      const Vec3i& d = ref.grid.dims();
      for (int k = 0; k < d.z(); ++k)
        for (int j = 0; j < d.y(); ++j)
          for (int i = 0; i < d.x(); ++i) values += split.grid.get(i, j, k) != ref.grid.get(i, j, k);
      const Vec3i& b = ref.grid.blockDims();
      for (int k = 0; k < b.z(); ++k)
        for (int j = 0; j < b.y(); ++j)
          for (int i = 0; i < b.x(); ++i) versions += split.grid.blockVersion(i, j, k) != ref.grid.blockVersion(i, j, k);
      CHECK(values == 0);
      CHECK(versions == 0);
    }
  }
}

TEST_CASE("the CSG reaches soil high above the ground: pillars under a tall plate and a floating cube") {
  // The CSG skips runs of columns whose tool range starts above their highest block that is
  // not uniform air (carve.cpp, csgColumns). Pillars of soil standing 1.2 m high under the
  // upper part of a tilted 2 m plate, and under a mesh cube passing 0.8 m above the ground,
  // must be cut there all the same: after each call every vertex holds at least
  // max(f_before, -f_t) at the end pose (the CSG, Eq. 6; the re-distancing only raises air).
  const double dx = 0.05;
  auto fill = [&](SparseGrid& g) {
    fillFlat(g, 0.013);
    // Pillars: boxes [x, x + 0.17] x [-0.43, 0.41] x [.., top], off the vertex layers (the
    // plate leans back, so its upper part passes over the two at x < 0).
    // Their tops end a cell or less below the top vertex of a block (z = 1.35 and 0.95).
    for (const auto& [x0, top] : {std::pair{-0.71, 1.33}, std::pair{-0.38, 0.93}, std::pair{0.21, 1.2}}) {
      const Vec3 lo(x0, -0.43, -0.5), hi(x0 + 0.17, 0.41, top);
      for (int k = 0; k < g.dims().z(); ++k)
        for (int j = 0; j < g.dims().y(); ++j)
          for (int i = 0; i < g.dims().x(); ++i) {
            const Vec3 p = g.position(i, j, k);
            const Vec3 q = (p - 0.5 * (lo + hi)).cwiseAbs() - 0.5 * (hi - lo);
            const double box = q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
            const double f = std::clamp(std::min(double(g.get(i, j, k)), box), -dx, dx);
            if (float(f) != g.get(i, j, k)) g.set(i, j, k, float(f));
          }
    }
  };
  auto cube = cubeMeshTool("/tmp/terracut_test_carve_pillars_cube.obj");
  auto plate = makePlateTool(1.0, 2.0, 0.05);
  auto box = makeBoxTool(Vec3::Constant(-0.2), Vec3::Constant(0.2));
  for (int tool = 0; tool < 3; ++tool) {
    CAPTURE(tool);
    SparseGrid grid(Vec3(-1.0, -1.0, -1.0), Vec3(1.6, 1.0, 1.6), dx);
    fill(grid);
    const ToolShape& shape = tool == 0 ? *plate : (tool == 1 ? *cube : *box);
    long high_cut = 0;  // pillar vertices above 0.4 m turned to air
    for (int s = 0; s < 10; ++s) {
      CAPTURE(s);
      Pose a, b;
      if (tool == 0) {  // the 60 deg plate from 0.3 m below the ground, yawed 0.2 rad about z
        // (so that its clipped ranges change along y), sliding and then turning
        Cut c;
        const Quat yaw(Eigen::AngleAxisd(0.2, Vec3::UnitZ()));
        a = platePose(c, 0.06 * s - 0.3);
        b = platePose(c, 0.06 * (s + 1) - 0.3);
        a.rotation = yaw * a.rotation;
        b.rotation = yaw * b.rotation;
        if (s >= 5) b.rotation = Quat(Eigen::AngleAxisd(0.03 * (s - 4), Vec3::UnitY())) * b.rotation;
        if (s > 5) a.rotation = Quat(Eigen::AngleAxisd(0.03 * (s - 5), Vec3::UnitY())) * a.rotation;
      } else if (tool == 2) {
        // A box cube tilted 0.05 rad, its bottom 6 +- 1 cm below the top of the pillar at
        // x < -0.5 (1.33 m): its range grown by dx starts at z = 1.25 there, two vertices below
        // the top vertex of the pillar's highest block (z = 1.35).
        const Quat tilt(Eigen::AngleAxisd(0.05, Vec3::UnitX()));
        a.position = Vec3(-1.0 + 0.07 * s, 0.013, 1.47);
        b.position = Vec3(-1.0 + 0.07 * (s + 1), 0.013, 1.47);
        a.rotation = b.rotation = tilt;
      } else {  // the cube 0.8 m above the ground, turning as it moves along x
        a.position = Vec3(0.12 * s, 0.013, 0.8);
        b.position = Vec3(0.12 * (s + 1), 0.013, 0.8);
        a.rotation = Quat(Eigen::AngleAxisd(0.1 * s, Vec3(1, 2, 3).normalized()));
        b.rotation = Quat(Eigen::AngleAxisd(0.1 * (s + 1), Vec3(1, 2, 3).normalized()));
      }
      SparseGrid before = grid;
      CarveOptions opt;
      opt.start_carved = s > 0;
      carve(grid, shape, a, b, opt);
      long below = 0;
      const Vec3i& d = grid.dims();
      for (int k = 0; k < d.z(); ++k)
        for (int j = 0; j < d.y(); ++j)
          for (int i = 0; i < d.x(); ++i) {
            const Vec3 p = grid.position(i, j, k);
            const double ft = shape.sdf(b.toLocal(p), nullptr);
            const double want = std::min(dx, std::max(double(before.get(i, j, k)), -ft));
            below += double(grid.get(i, j, k)) < want - 1e-6;
            high_cut += p.z() > 0.4 && before.get(i, j, k) < 0.0f && grid.get(i, j, k) > 0.0f;
          }
      CHECK(below == 0);
    }
    CHECK(high_cut > (tool == 0 ? 300 : (tool == 1 ? 100 : 30)));
  }
}

TEST_CASE("carve into a reused result gives what a fresh result holds, an empty step included") {
  // The in-place carve() keeps the removed list's storage; every field must still be the
  // step's own: a deep first step, a shallower one, then a pose pair that misses the grid.
  auto plate = makePlateTool(1.0, 1.0, 0.05);
  SparseGrid a(Vec3(-0.8, -0.75, -0.8), Vec3(1.5, 0.75, 0.3), 0.05), b = a;
  fillFlat(a, 0.013);
  fillFlat(b, 0.013);
  Cut deep, shallow;
  deep.depth = 0.4;
  shallow.depth = 0.1;
  Pose far_a = platePose(deep, 0.0), far_b = far_a;
  far_a.position = Vec3(0.0, 0.0, 5.0);
  far_b.position = Vec3(0.1, 0.0, 5.0);
  const std::array<std::pair<Pose, Pose>, 3> steps = {
      std::pair{platePose(deep, 0.0), platePose(deep, 0.2)}, std::pair{platePose(shallow, 0.3), platePose(shallow, 0.35)},
      std::pair{far_a, far_b}};
  CarveResult reused;
  for (size_t s = 0; s < steps.size(); ++s) {
    CAPTURE(s);
    const CarveResult fresh = carve(a, *plate, steps[s].first, steps[s].second, CarveOptions{});
    carve(b, *plate, steps[s].first, steps[s].second, CarveOptions{}, reused);
    checkSameResult(reused, fresh);
    // Each step leaves fewer samples than the one before it, so a list not emptied shows.
    if (s == 0) CHECK(fresh.removed.size() > 500);
    if (s == 1) CHECK((fresh.removed.size() > 20 && fresh.removed.size() < 400));
    if (s == 2) CHECK((fresh.removed.empty() && fresh.substeps > 0));
  }
}
