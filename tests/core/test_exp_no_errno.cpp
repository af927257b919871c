// expNoErrno against std::exp, bit for bit: the slope march's weights, and through them every
// logged force, must not depend on which of the two computed them.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

#include "core/exp_no_errno.h"

using namespace terracut;

namespace {
uint64_t bits(double x) {
  uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}
}  // namespace

TEST_CASE("expNoErrno equals std::exp bit for bit: the march's arguments, the table's edges, the limits") {
  // On glibc (this project's machines) it is the library's own exponential, without the wrapper.
#if defined(__GLIBC__)
  CHECK(expNoErrnoIsDirect());
#endif
  auto same = [&](double x) {
    const double a = expNoErrno(x), b = std::exp(x);
    if (std::isnan(b)) {
      CHECK(std::isnan(a));
    } else if (bits(a) != bits(b)) {
      FAIL_CHECK("exp(" << x << "): " << a << " against std::exp " << b);
    }
  };
  // The march's arguments: -distance / decay, from 0 to a few dozen decay lengths, densely.
  for (int i = 0; i <= 200000; ++i) same(-1e-4 * i);
  // Random arguments over the whole finite range, and near the overflow and underflow limits.
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> wide(-760.0, 720.0), tiny(-1e-8, 1e-8);
  for (int i = 0; i < 200000; ++i) same(wide(rng));
  for (int i = 0; i < 20000; ++i) same(tiny(rng));
  for (double x : {0.0, -0.0, 1.0, -1.0, 709.78, 709.79, 710.0, -708.4, -745.1, -745.2, -800.0, 1e-300, -1e-300,
                   std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::denorm_min()}) {
    same(x);
  }
}
