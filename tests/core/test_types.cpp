// core/types.h: OuterSum gives the bits of the matrix expression it replaces; Aabb::corner.
#include <doctest/doctest.h>

#include <cstring>
#include <random>

#include "core/types.h"

using namespace terracut;

TEST_CASE("OuterSum equals m += u v^T of Eigen bit for bit, over many points of mixed scale") {
  std::mt19937_64 rng(20261222);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (const double scale : {1e-3, 1.0, 37.5}) {
    CAPTURE(scale);
    OuterSum sum;
    Mat3 expected = Mat3::Zero();
    for (int n = 0; n < 5000; ++n) {
      const Vec3 d(scale * uni(rng), scale * uni(rng), 1e-6 + uni(rng));
      const double w = std::abs(uni(rng)) / 4096.0;
      sum.add(w * d, d);
      expected += w * d * d.transpose();  // the fit's form (carve.cpp, fitToolPlane)
    }
    const Mat3 got = sum.matrix();
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        CAPTURE(a);
        CAPTURE(b);
        CHECK(std::memcmp(&got(a, b), &expected(a, b), sizeof(double)) == 0);
      }
    }
  }
}

TEST_CASE("OuterSum: element (a, b) is the sum of u_a v_b") {
  OuterSum sum;
  sum.add(Vec3(1, 2, 3), Vec3(10, 20, 30));
  const Mat3 m = sum.matrix();
  CHECK(m(0, 1) == 20.0);
  CHECK(m(1, 0) == 20.0);
  CHECK(m(0, 2) == 30.0);
  CHECK(m(2, 0) == 30.0);
  CHECK(m(2, 1) == 60.0);
  CHECK(m(1, 2) == 60.0);
  sum.add(Vec3(0, 1, 0), Vec3(1, 0, 0));  // adds 1 at (1, 0) only
  CHECK(sum.matrix()(1, 0) == 21.0);
  CHECK(sum.matrix()(0, 1) == 20.0);
}

TEST_CASE("Aabb::corner: bit 0 of the index picks hi.x, bit 1 hi.y, bit 2 hi.z") {
  Aabb b;
  b.extend(Vec3(-1, 2, -3));
  b.extend(Vec3(4, 5, 6));
  CHECK(b.corner(0) == Vec3(-1, 2, -3));
  CHECK(b.corner(1) == Vec3(4, 2, -3));
  CHECK(b.corner(2) == Vec3(-1, 5, -3));
  CHECK(b.corner(4) == Vec3(-1, 2, 6));
  CHECK(b.corner(7) == Vec3(4, 5, 6));
  // the eight corners span the box
  Aabb back;
  for (int c = 0; c < 8; ++c) back.extend(b.corner(c));
  CHECK(back.lo == b.lo);
  CHECK(back.hi == b.hi);
}
