// Phase timing bookkeeping (src/sim/timing.*) with hand-fed times: medians, sums, the
// per-step table with absent phases as 0. No clock is read by these checks.
#include <doctest/doctest.h>

#include "sim/timing.h"

using namespace terracut;

TEST_CASE("median of odd, even, empty and unsorted samples") {
  CHECK(median({}) == 0.0);
  CHECK(median({3.0}) == 3.0);
  CHECK(median({5.0, 1.0, 3.0}) == 3.0);
  CHECK(median({4.0, 1.0, 3.0, 2.0}) == 2.5);
}

TEST_CASE("PhaseTimings: per-step rows in first-seen phase order, stats and median of sums") {
  PhaseTimings t;
  t.beginStep();
  t.add("carve", 1.0);
  t.add("fee", 2.0);
  t.add("carve", 0.5);  // accumulates within a step
  t.beginStep();
  t.add("carve", 3.0);
  t.beginStep();
  t.add("fee", 4.0);
  t.add("render", 10.0);
  const auto per = t.perStepJson();
  CHECK(per["unit"] == "ms");
  CHECK(per["phases"] == nlohmann::json({"carve", "fee", "render"}));
  CHECK(per["steps"] == nlohmann::json::parse("[[1.5, 2.0, 0.0], [3.0, 0.0, 0.0], [0.0, 4.0, 10.0]]"));
  const auto st = t.statsJson();
  CHECK(st["carve"]["median_ms"] == 1.5);
  CHECK(st["carve"]["max_ms"] == 3.0);
  CHECK(st["carve"]["total_ms"] == 4.5);
  CHECK(st["carve"]["mean_ms"] == 1.5);
  CHECK(st["render"]["median_ms"] == 0.0);
  // Sums per step of carve + fee: 3.5, 3, 4 -> median 3.5.
  CHECK(t.medianOfSum({"carve", "fee"}) == 3.5);
}

TEST_CASE("a Stopwatch never runs backwards") {
  Stopwatch sw;
  const double a = sw.ms();
  const double b = sw.ms();
  CHECK(a >= 0.0);
  CHECK(b >= a);
}
