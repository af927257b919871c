// core/types.h: OuterSum gives the bits of the matrix expression it replaces.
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
