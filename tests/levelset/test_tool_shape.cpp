#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "core/error.h"
#include "core/types.h"
#include "levelset/obj_tool.h"
#include "levelset/tool_shape.h"

using namespace terracut;

namespace {
void checkSdf(const ToolShape& t, const Vec3& p, double d, const Vec3& c) {
  Vec3 got;
  const double v = t.sdf(p, &got);
  INFO("p = " << p.transpose());
  // Distances [m] of order 1: an absolute 1e-12 m (d is 0 on the surface).
  CHECK(std::abs(v - d) <= 1e-12);
  CHECK((got - c).norm() < 1e-12);
  CHECK(std::abs(t.sdf(p, nullptr) - d) <= 1e-12);
}
}  // namespace

TEST_CASE("box SDF is exact inside, outside, at edges and corners") {
  auto box = makeBoxTool(Vec3(-1, -2, -0.5), Vec3(1, 2, 0.5));
  CHECK(box->isBox());
  // Inside: nearest face.
  checkSdf(*box, Vec3(0.2, 0.1, 0.3), -0.2, Vec3(0.2, 0.1, 0.5));
  checkSdf(*box, Vec3(0.9, 0.0, 0.0), -0.1, Vec3(1.0, 0.0, 0.0));
  checkSdf(*box, Vec3(0.0, -1.75, -0.1), -0.25, Vec3(0.0, -2.0, -0.1));
  // Outside a face, an edge, a corner.
  checkSdf(*box, Vec3(3, 0, 0), 2.0, Vec3(1, 0, 0));
  checkSdf(*box, Vec3(2, 3, 0), std::sqrt(2.0), Vec3(1, 2, 0));
  checkSdf(*box, Vec3(2, 3, 1.5), std::sqrt(3.0), Vec3(1, 2, 0.5));
  checkSdf(*box, Vec3(-1.3, -2.4, 0.0), 0.5, Vec3(-1, -2, 0));
  // On the surface.
  checkSdf(*box, Vec3(1, 0.3, 0.2), 0.0, Vec3(1, 0.3, 0.2));
  const Aabb b = box->localBounds();
  CHECK((b.lo - Vec3(-1, -2, -0.5)).norm() == 0.0);
  CHECK((b.hi - Vec3(1, 2, 0.5)).norm() == 0.0);
}

TEST_CASE("plate follows the tool frame of docs/model.md section 10 and meshes into 12 outward triangles") {
  auto plate = makePlateTool(5.0, 2.5, 0.05);
  const Aabb b = plate->localBounds();
  CHECK((b.lo - Vec3(-2.5, 0.0, -0.05)).norm() < 1e-15);
  CHECK((b.hi - Vec3(2.5, 2.5, 0.0)).norm() < 1e-15);
  // Front face z = 0: a point 0.1 in front of the face centre.
  checkSdf(*plate, Vec3(0.0, 1.0, 0.1), 0.1, Vec3(0.0, 1.0, 0.0));
  // Below the edge.
  checkSdf(*plate, Vec3(0.0, -0.2, -0.02), 0.2, Vec3(0.0, 0.0, -0.02));

  std::vector<Vec3> v;
  std::vector<int> idx;
  plate->triangles(v, idx);
  REQUIRE(v.size() == 8);
  REQUIRE(idx.size() == 36);
  const Vec3 centre(0.0, 1.25, -0.025);
  double volume = 0.0;  // divergence theorem: sum of signed tetrahedra = box volume
  for (size_t t = 0; t < 12; ++t) {
    const Vec3& a = v[idx[3 * t]];
    const Vec3& bb = v[idx[3 * t + 1]];
    const Vec3& c = v[idx[3 * t + 2]];
    const Vec3 n = (bb - a).cross(c - a);
    CHECK(n.norm() > 0.0);
    CHECK(n.dot((a + bb + c) / 3.0 - centre) > 0.0);  // outward
    volume += a.dot(bb.cross(c)) / 6.0;
  }
  CHECK(volume == doctest::Approx(5.0 * 2.5 * 0.05).scale(0).epsilon(1e-12));
}

TEST_CASE("tool pose: the example frame of docs/model.md section 10 and world/local round trip") {
  const Quat q = toolFrame(Vec3(0.866, 0, 0.5), Vec3(0, 1, 0));
  Pose pose;
  pose.rotation = q;
  pose.position = Vec3(1.0, 2.0, -0.5);
  const Vec3 n = Vec3(0.866, 0, 0.5).normalized();
  CHECK((pose.dirToWorld(Vec3::UnitZ()) - n).norm() < 1e-12);
  CHECK((pose.dirToWorld(Vec3::UnitX()) - Vec3::UnitY()).norm() < 1e-12);
  CHECK((pose.dirToWorld(Vec3::UnitY()) - n.cross(Vec3::UnitY())).norm() < 1e-12);
  // +y runs up and back: the top leans towards -x.
  CHECK(pose.dirToWorld(Vec3::UnitY()).z() > 0.0);
  CHECK(pose.dirToWorld(Vec3::UnitY()).x() < 0.0);
  const Vec3 p(0.3, -0.7, 2.0);
  CHECK((pose.toLocal(pose.toWorld(p)) - p).norm() < 1e-12);
  // A world point 0.1 in front of the cutting face, 1 m up the tool.
  auto plate = makePlateTool(5.0, 2.5, 0.05);
  const Vec3 w = pose.toWorld(Vec3(0, 1, 0)) + 0.1 * n;
  CHECK(plate->sdf(pose.toLocal(w), nullptr) == doctest::Approx(0.1).scale(0).epsilon(1e-12));
}

TEST_CASE("tool shapes reject bad input") {
  CHECK_THROWS_AS(makePlateTool(0.0, 1.0, 0.1), Error);
  CHECK_THROWS_AS(makePlateTool(1.0, -1.0, 0.1), Error);
  CHECK_THROWS_AS(makeBoxTool(Vec3(0, 0, 0), Vec3(1, 0, 1)), Error);
  CHECK_THROWS_AS(makeMeshTool("/nonexistent/tool.obj"), Error);
}

TEST_CASE("mesh tool: a closed OBJ cube has the box's signed distance") {
  auto mesh = testing::objTool("/tmp/terracut_test_tool_cube.obj", testing::kUnitCubeObj);
  auto box = makeBoxTool(Vec3(0, 0, 0), Vec3(1, 1, 1));
  CHECK_FALSE(mesh->isBox());
  const Vec3 pts[] = {Vec3(0.5, 0.5, 0.5), Vec3(0.2, 0.6, 0.9), Vec3(1.5, 0.5, 0.5),
                      Vec3(1.5, 1.5, 0.5), Vec3(-0.3, 1.4, 1.2), Vec3(0.95, 0.1, 0.4)};
  for (const Vec3& p : pts) {
    INFO("p = " << p.transpose());
    Vec3 cm, cb;
    CHECK(mesh->sdf(p, &cm) == doctest::Approx(box->sdf(p, &cb)).scale(0).epsilon(1e-9));
    CHECK(std::abs(mesh->sdf(p, nullptr) - box->sdf(p, nullptr)) < 1e-9);
    CHECK((cm - p).norm() == doctest::Approx((cb - p).norm()).scale(0).epsilon(1e-9));
  }
  std::vector<Vec3> v;
  std::vector<int> idx;
  mesh->triangles(v, idx);
  CHECK(idx.size() == 36);
}

TEST_CASE("thinnest wall: a box's smallest extent, a mesh's thinnest plate however thick its box") {
  CHECK(makePlateTool(1.0, 0.8, 0.03)->thinnest() == 0.03);
  CHECK(makeBoxTool(Vec3(0, 0, 0), Vec3(0.5, 0.2, 0.7))->thinnest() == 0.2);
  // The unit cube as a mesh: every ray from a face's centroid leaves through the opposite face.
  CHECK(testing::objTool("/tmp/terracut_test_tool_thinnest_cube.obj", testing::kUnitCubeObj)->thinnest() ==
        doctest::Approx(1.0).scale(0).epsilon(1e-12));
  // 1 cm plates: a cutting plate and a top plate reaching 0.6 m back (box 1 x 1 x 0.6 m).
  auto bucket = makeMeshTool(std::string(TERRACUT_SOURCE_DIR) + "/experiments/hard/assets/thin_walled_tool.obj");
  const Aabb b = bucket->localBounds();
  CHECK((b.hi - b.lo).minCoeff() == doctest::Approx(0.6).scale(0).epsilon(1e-12));
  CHECK(bucket->thinnest() == doctest::Approx(0.01).scale(0).epsilon(1e-12));
}

TEST_CASE("bucket: floor, back and side walls of docs/model.md section 10, its signed distance at hand-computed points (exact outside and away from the joints), its cavity") {
  // width 1, length 0.8, height 0.5, plates 0.05: the cavity is x in [-0.45, 0.45],
  // y in [0, 0.75], z in [0, 0.5].
  auto bucket = makeBucketTool(1.0, 0.8, 0.5, 0.05);
  CHECK_FALSE(bucket->isBox());
  CHECK(bucket->thinnest() == 0.05);
  const Aabb b = bucket->localBounds();
  CHECK((b.lo - Vec3(-0.5, 0.0, -0.05)).norm() < 1e-15);
  CHECK((b.hi - Vec3(0.5, 0.8, 0.5)).norm() < 1e-15);
  // In the cavity: the floor's inner face (the cutting face z = 0) is nearest at its middle,
  // a side wall's inner face near the side.
  checkSdf(*bucket, Vec3(0.0, 0.3, 0.2), 0.2, Vec3(0.0, 0.3, 0.0));
  checkSdf(*bucket, Vec3(0.4, 0.3, 0.3), 0.05, Vec3(0.45, 0.3, 0.3));
  checkSdf(*bucket, Vec3(0.1, 0.7, 0.3), 0.05, Vec3(0.1, 0.75, 0.3));
  // Inside a plate: the floor below the cavity, a side wall, and a joint of the two (inside
  // both: 0.015 from the outer face x = -0.5, 0.02 from z = -0.05).
  checkSdf(*bucket, Vec3(0.0, 0.3, -0.01), -0.01, Vec3(0.0, 0.3, 0.0));
  checkSdf(*bucket, Vec3(-0.48, 0.4, 0.2), -0.02, Vec3(-0.5, 0.4, 0.2));
  checkSdf(*bucket, Vec3(-0.485, 0.4, -0.03), -0.015, Vec3(-0.5, 0.4, -0.03));
  // Outside: behind the back wall, above a side wall's rim, below the floor, and in front of
  // the open lip (nearest: the cutting edge's middle).
  checkSdf(*bucket, Vec3(0.0, 1.0, 0.2), 0.2, Vec3(0.0, 0.8, 0.2));
  checkSdf(*bucket, Vec3(-0.475, 0.4, 0.6), 0.1, Vec3(-0.475, 0.4, 0.5));
  checkSdf(*bucket, Vec3(0.1, 0.3, -0.15), 0.1, Vec3(0.1, 0.3, -0.05));
  checkSdf(*bucket, Vec3(0.0, -0.1, 0.2), std::sqrt(0.05), Vec3(0.0, 0.0, 0.0));

  const std::vector<Aabb> parts = bucket->boxes();
  REQUIRE(parts.size() == 4);
  // The boxes are the solid: a point is inside the bucket exactly when inside one of them.
  for (const Vec3& p : {Vec3(0.0, 0.3, 0.2), Vec3(-0.48, 0.4, 0.2), Vec3(0.0, 0.78, 0.4), Vec3(0.3, 0.5, -0.02),
                        Vec3(0.0, -0.1, 0.2), Vec3(0.49, 0.79, 0.49)}) {
    bool in = false;
    for (const Aabb& a : parts) in = in || ((p.array() > a.lo.array()).all() && (p.array() < a.hi.array()).all());
    INFO("p = " << p.transpose());
    CHECK(in == (bucket->sdf(p, nullptr) < 0.0));
  }
  Aabb cavity;
  REQUIRE(bucket->carryRegion(&cavity));
  CHECK((cavity.lo - Vec3(-0.45, 0.0, 0.0)).norm() < 1e-15);
  CHECK((cavity.hi - Vec3(0.45, 0.75, 0.5)).norm() < 1e-15);
  std::vector<Vec3> v;
  std::vector<int> idx;
  bucket->triangles(v, idx);
  CHECK(v.size() == 32);
  CHECK(idx.size() == 4 * 36);
  for (int i : idx) CHECK((i >= 0 && i < int(v.size())));
  // A plate and a box carry nothing; a box is its own single box.
  CHECK_FALSE(makePlateTool(1.0, 1.0, 0.05)->carryRegion(nullptr));
  REQUIRE(makeBoxTool(Vec3(0, 0, 0), Vec3(1, 2, 3))->boxes().size() == 1);
  CHECK((makeBoxTool(Vec3(0, 0, 0), Vec3(1, 2, 3))->boxes()[0].hi - Vec3(1, 2, 3)).norm() == 0.0);

  CHECK_THROWS_AS(makeBucketTool(0.1, 0.8, 0.5, 0.05), Error);   // width = 2 thickness: no cavity
  CHECK_THROWS_AS(makeBucketTool(1.0, 0.05, 0.5, 0.05), Error);  // length = thickness
  CHECK_THROWS_AS(makeBucketTool(1.0, 0.8, 0.0, 0.05), Error);
  CHECK_THROWS_AS(makeBucketTool(1.0, 0.8, 0.5, std::nan("")), Error);
}

TEST_CASE("mesh tool: overlapping closed parts are refused, naming the parts and the remedy") {
  // Two unit cubes, the second shifted by 0.5 m along x: a union of overlapping parts, whose
  // signed distance takes its sign from the inner faces (soil was left inside the tool).
  const std::string path = "/tmp/terracut_test_tool_overlap.obj";
  std::FILE* f = std::fopen(path.c_str(), "w");
  REQUIRE(f != nullptr);
  std::fputs(testing::kUnitCubeObj, f);
  std::fputs("v 0.5 0 0\nv 1.5 0 0\nv 0.5 1 0\nv 1.5 1 0\nv 0.5 0 1\nv 1.5 0 1\nv 0.5 1 1\nv 1.5 1 1\n"
             "f 9 13 15 11\nf 10 12 16 14\nf 9 10 14 13\nf 11 15 16 12\nf 9 11 12 10\nf 13 14 16 15\n",
             f);
  std::fclose(f);
  std::string message;
  try {
    makeMeshTool(path);
  } catch (const Error& e) {
    message = e.what();
  }
  std::remove(path.c_str());
  CHECK(message.find("parts 1 and 2 overlap") != std::string::npos);
  CHECK(message.find("boolean union") != std::string::npos);
}
