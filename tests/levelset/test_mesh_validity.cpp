// levelset/mesh_validity.h on meshes whose topology and volume are known exactly: the unit
// cube (volume 1, closed), the cube inside out (volume -1), the cube without its top (open,
// faces down), a flat sheet facing up (projected area = its footprint).
#include <doctest/doctest.h>

#include <functional>
#include <string>
#include <vector>

#include "core/error.h"
#include "levelset/mesh_validity.h"

using namespace terracut;

namespace {

struct Mesh {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> t;
};

// The unit cube [0,1]^3, counter-clockwise seen from outside; optionally without the top.
Mesh cube(bool top = true, bool inverted = false) {
  Mesh m;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) m.v.push_back(Vec3(i, j, k));
  auto id = [](int i, int j, int k) { return i + 2 * j + 4 * k; };
  auto quad = [&](int a, int b, int c, int d) {
    m.t.push_back(inverted ? Eigen::Vector3i(a, c, b) : Eigen::Vector3i(a, b, c));
    m.t.push_back(inverted ? Eigen::Vector3i(a, d, c) : Eigen::Vector3i(a, c, d));
  };
  quad(id(0, 0, 0), id(0, 1, 0), id(1, 1, 0), id(1, 0, 0));  // bottom, -z
  if (top) quad(id(0, 0, 1), id(1, 0, 1), id(1, 1, 1), id(0, 1, 1));  // top, +z
  quad(id(0, 0, 0), id(1, 0, 0), id(1, 0, 1), id(0, 0, 1));  // y = 0, -y
  quad(id(1, 1, 0), id(0, 1, 0), id(0, 1, 1), id(1, 1, 1));  // y = 1, +y
  quad(id(0, 1, 0), id(0, 0, 0), id(0, 0, 1), id(0, 1, 1));  // x = 0, -x
  quad(id(1, 0, 0), id(1, 1, 0), id(1, 1, 1), id(1, 0, 1));  // x = 1, +x
  return m;
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("mesh validity: the unit cube is closed with volume 1, inside out it is refused") {
  const Mesh c = cube();
  const MeshTopology t = analyseMesh(c.v, c.t);
  CHECK(t.closed());
  CHECK(t.signed_volume == doctest::Approx(1.0).scale(0).epsilon(1e-15));
  CHECK(t.up_area == doctest::Approx(0.0).scale(1.0).epsilon(1e-15));
  CHECK(errorOf([&] { checkToolMesh(t, "cube"); }) == "");
  CHECK(errorOf([&] { checkTerrainMesh(t, "cube", nullptr); }) == "");

  const Mesh inv = cube(true, true);
  const MeshTopology ti = analyseMesh(inv.v, inv.t);
  CHECK(ti.closed());
  CHECK(ti.signed_volume == doctest::Approx(-1.0).scale(0).epsilon(1e-15));
  CHECK(errorOf([&] { checkToolMesh(ti, "inv.obj"); }).find("inside out") != std::string::npos);
  CHECK(errorOf([&] { checkTerrainMesh(ti, "inv.obj", nullptr); }).find("inside out") != std::string::npos);
}

namespace {
/// `m` with `other`'s vertices (scaled by s about c, then shifted by d) and triangles appended.
Mesh withPart(Mesh m, const Mesh& other, double s, const Vec3& d) {
  const int base = int(m.v.size());
  const Vec3 c(0.5, 0.5, 0.5);
  for (const Vec3& p : other.v) m.v.push_back(c + s * (p - c) + d);
  for (const Eigen::Vector3i& f : other.t) m.t.push_back(f + Eigen::Vector3i::Constant(base));
  return m;
}
}  // namespace

TEST_CASE("mesh validity: every closed part outward, unless it is a cavity inside another") {
  const Mesh box = cube(), inv = cube(true, true);
  // An inverted cube beside the cube: total volume 0 <= 0 (refused as before) ...
  const MeshTopology beside = analyseMesh(withPart(box, inv, 1.0, Vec3(3, 0, 0)).v, withPart(box, inv, 1.0, Vec3(3, 0, 0)).t);
  CHECK(beside.components == 2);
  CHECK(beside.inverted_components == 1);
  // ... and a small inverted cube beside a large cube: total volume positive (8 - 1), accepted before.
  const Mesh big_and_small = withPart(withPart(Mesh{}, box, 2.0, Vec3(0, 0, 0)), inv, 1.0, Vec3(5, 0, 0));
  const MeshTopology bs = analyseMesh(big_and_small.v, big_and_small.t);
  CHECK(bs.closed());
  CHECK(bs.signed_volume == doctest::Approx(7.0).scale(0).epsilon(1e-12));
  CHECK(bs.inverted_components == 1);
  CHECK(errorOf([&] { checkToolMesh(bs, "two.obj"); }).find("1 of its 2 parts are inside out") != std::string::npos);
  CHECK(errorOf([&] { checkTerrainMesh(bs, "two.obj", nullptr); }).find("parts are inside out") != std::string::npos);
  // An inverted copy on the cube itself (its own vertices at the same places): volume 0 + a
  // positive 8-cube elsewhere makes the total positive; the copy's vertices lie on the cube's
  // surface, not inside it: refused.
  const Mesh copy = withPart(withPart(box, inv, 1.0, Vec3(0, 0, 0)), box, 2.0, Vec3(6, 0, 0));
  const MeshTopology tc = analyseMesh(copy.v, copy.t);
  CHECK(tc.signed_volume == doctest::Approx(8.0).scale(0).epsilon(1e-12));
  CHECK(tc.inverted_components == 1);
  // A hollow cube: an outward 3-cube with an inward unit cube inside it (a cavity): accepted,
  // volume 27 - 1.
  const Mesh hollow = withPart(withPart(Mesh{}, box, 3.0, Vec3(0, 0, 0)), inv, 1.0, Vec3(0, 0, 0));
  const MeshTopology th = analyseMesh(hollow.v, hollow.t);
  CHECK(th.components == 2);
  CHECK(th.inverted_components == 0);
  CHECK(th.signed_volume == doctest::Approx(26.0).scale(0).epsilon(1e-12));
  CHECK(errorOf([&] { checkToolMesh(th, "hollow.obj"); }) == "");
  // Two outward cubes: accepted.
  const Mesh two = withPart(box, box, 1.0, Vec3(2, 0, 0));
  CHECK(analyseMesh(two.v, two.t).inverted_components == 0);
}

namespace {
/// A box [lo, hi] as a closed outward part (the unit cube's corners moved there).
Mesh boxPart(Mesh m, const Vec3& lo, const Vec3& hi) {
  const Mesh c = cube();
  const int base = int(m.v.size());
  for (const Vec3& p : c.v) m.v.push_back(lo + p.cwiseProduct(hi - lo));
  for (const Eigen::Vector3i& f : c.t) m.t.push_back(f + Eigen::Vector3i::Constant(base));
  return m;
}
}  // namespace

TEST_CASE("mesh validity: outward parts that overlap or nest are named, touching or coincident ones are not") {
  // The pseudonormal sign of such a union comes from its inner faces: two boxes overlapping by
  // 0.2 m carved 6 % less than the one box they make, a box nested in another 5 % less.
  const Mesh one = boxPart(Mesh{}, Vec3(0, 0, 0), Vec3(1, 0.8, 0.2));
  CHECK(overlappingParts(one.v, one.t) == "");
  // Nested: the inner box's vertices lie inside the outer one.
  const Mesh nested = boxPart(one, Vec3(0.3, 0.2, 0.05), Vec3(0.7, 0.6, 0.15));
  CHECK(overlappingParts(nested.v, nested.t).find("parts 1 and 2 overlap (a vertex of part 2 lies inside part 1)") == 0);
  // Overlapping along x with the same y and z extents: every vertex of each lies on the other's
  // surface, and their inner faces lie inside the other (their centres are strictly inside).
  const Mesh along = boxPart(boxPart(Mesh{}, Vec3(0, 0, 0), Vec3(0.6, 0.8, 0.2)), Vec3(0.4, 0, 0), Vec3(1, 0.8, 0.2));
  CHECK(overlappingParts(along.v, along.t).find("overlap") != std::string::npos);
  // Crossing like a plus sign: no vertex of either inside the other.
  const Mesh cross = boxPart(boxPart(Mesh{}, Vec3(0, 0.3, 0), Vec3(1, 0.5, 0.2)), Vec3(0.4, 0, -0.1), Vec3(0.6, 0.8, 0.3));
  CHECK(overlappingParts(cross.v, cross.t).find("overlap") != std::string::npos);
  // Abutting (sharing the face x = 0.5), apart, and a coincident copy: no overlap.
  const Mesh abut = boxPart(boxPart(Mesh{}, Vec3(0, 0, 0), Vec3(0.5, 0.8, 0.2)), Vec3(0.5, 0, 0), Vec3(1, 0.8, 0.2));
  CHECK(overlappingParts(abut.v, abut.t) == "");
  const Mesh apart = boxPart(boxPart(Mesh{}, Vec3(0, 0, 0), Vec3(0.4, 0.8, 0.2)), Vec3(0.6, 0, 0), Vec3(1, 0.8, 0.2));
  CHECK(overlappingParts(apart.v, apart.t) == "");
  const Mesh copy = boxPart(one, Vec3(0, 0, 0), Vec3(1, 0.8, 0.2));
  CHECK(overlappingParts(copy.v, copy.t) == "");
  // A cavity (an inward part inside an outward one) is no outward part.
  const Mesh hollow = withPart(withPart(Mesh{}, cube(), 3.0, Vec3(0, 0, 0)), cube(true, true), 1.0, Vec3(0, 0, 0));
  CHECK(overlappingParts(hollow.v, hollow.t) == "");
}

TEST_CASE("mesh validity: a box without its top is neither a solid nor a sheet") {
  const Mesh open = cube(false);
  const MeshTopology t = analyseMesh(open.v, open.t);
  CHECK_FALSE(t.closed());
  CHECK(t.boundary_edges == 4);
  CHECK(t.up_area == doctest::Approx(-1.0).scale(0).epsilon(1e-15));  // the bottom, facing down
  CHECK(errorOf([&] { checkToolMesh(t, "open.obj"); }).find("closed") != std::string::npos);
  CHECK(errorOf([&] { checkTerrainMesh(t, "open.obj", nullptr); }).find("sheet facing up") != std::string::npos);
}

TEST_CASE("mesh validity: an upward sheet must cover the grid's horizontal extent") {
  Mesh s;
  s.v = {Vec3(-2, -2, 0), Vec3(3, -2, 0), Vec3(3, 2, 0.5), Vec3(-2, 2, 0.5)};
  s.t = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)};
  const MeshTopology t = analyseMesh(s.v, s.t);
  CHECK(t.up_area == doctest::Approx(20.0).scale(0).epsilon(1e-15));  // 5 m x 4 m footprint
  Aabb inside;
  inside.extend(Vec3(-1, -1, -1));
  inside.extend(Vec3(3, 2, 1));
  CHECK(errorOf([&] { checkTerrainMesh(t, "sheet.obj", &inside); }) == "");
  Aabb wider = inside;
  wider.extend(Vec3(4, 0, 0));
  CHECK(errorOf([&] { checkTerrainMesh(t, "sheet.obj", &wider); }).find("cover the grid") != std::string::npos);
  // Reversed: the sheet faces down.
  Mesh r = s;
  for (auto& f : r.t) std::swap(f[1], f[2]);
  CHECK(errorOf([&] { checkTerrainMesh(analyseMesh(r.v, r.t), "down.obj", &inside); }).find("facing up") !=
        std::string::npos);
  // Two triangles traversing their shared edge in the same direction.
  Mesh bad = s;
  std::swap(bad.t[1][1], bad.t[1][2]);
  CHECK(analyseMesh(bad.v, bad.t).misoriented_edges == 1);
  CHECK(errorOf([&] { checkTerrainMesh(analyseMesh(bad.v, bad.t), "bad.obj", nullptr); }).find("consistently") !=
        std::string::npos);
}
