// particles/surcharge.*: wedge footprints, Q per slice, removed volume per slice.
#include <doctest/doctest.h>

#include <cmath>

#include "particles/surcharge.h"
#include "particle_helpers.h"

using namespace terracut;

TEST_CASE("surcharge: footprint is the plan-view strip of width w_s along the wedge segment") {
  const SliceRecord s = test::sliceAlong(2, Vec3(0, 0, 0), Vec3(1, 0, 0.5));  // rising slope
  const Vec3 up(0, 0, 1);
  CHECK(std::abs(footprintDistance(s, Vec3(0.5, 0.0, 0.25), 0.2, up)) < 1e-12);
  CHECK(footprintDistance(s, Vec3(0.5, 0.09, 3.0), 0.2, up) == doctest::Approx(0.09).scale(0));  // height is irrelevant
  CHECK(footprintDistance(s, Vec3(0.5, 0.11, 0.25), 0.2, up) < 0.0);
  CHECK(footprintDistance(s, Vec3(-0.01, 0.0, 0.0), 0.2, up) < 0.0);
  CHECK(footprintDistance(s, Vec3(1.01, 0.0, 0.5), 0.2, up) < 0.0);
  SliceRecord off = s;
  off.active = false;
  CHECK(footprintDistance(off, Vec3(0.5, 0.0, 0.25), 0.2, up) < 0.0);
}

TEST_CASE("surcharge: Q sums the downward force per slice width, each contact once") {
  // Binary-exact coordinates, so that the shared edge is an exact tie.
  const std::vector<SliceRecord> slices = {test::sliceAlong(0, Vec3(0, 0.25, 0), Vec3(1, 0.25, 0)),
                                           test::sliceAlong(1, Vec3(0, 0.75, 0), Vec3(1, 0.75, 0))};
  std::vector<TerrainContact> c = {
      {Vec3(0.3, 0.25, 0), Vec3(5, 0, -100)},  // slice 0, the horizontal part does not count
      {Vec3(0.5, 0.50, 0), Vec3(0, 0, -40)},   // on the shared edge: the lower index
      {Vec3(0.5, 0.70, 0), Vec3(0, 0, -10)},   // slice 1
      {Vec3(1.5, 0.25, 0), Vec3(0, 0, -1000)}, // beyond the wedge: no slice
  };
  const auto q = surchargePerSlice(c, slices, 0.5, Vec3(0, 0, -9.81));
  CHECK(q.at(0) == doctest::Approx(280.0).scale(0));
  CHECK(q.at(1) == doctest::Approx(20.0).scale(0));
  CHECK(q.size() == 2);
}

TEST_CASE("surcharge: removed volume per slice uses floor(s / w_s) at the tool points") {
  CarveResult carve;
  auto add = [&](double y, double v) {
    RemovedSample r;
    r.vertex = Vec3i::Zero();
    r.position = Vec3::Zero();
    r.tool_point = Vec3(1.0, y, 0.0);
    r.volume = v;
    carve.removed.push_back(r);
  };
  add(0.05, 1.0);
  add(0.09, 2.0);
  add(-0.01, 4.0);
  add(0.25, 8.0);
  const auto v = removedVolumePerSlice(carve, Vec3(0, 0, 0), Vec3(0, 1, 0), 0.1);
  CHECK(v.at(0) == 3.0);
  CHECK(v.at(-1) == 4.0);
  CHECK(v.at(2) == 8.0);
  CHECK(v.size() == 3);
  // w from the slice records: u x h, with h = +x and u = +z, is +y.
  const std::vector<SliceRecord> slices = {test::sliceAlong(0, Vec3(0, 0, 0), Vec3(1, 0, 0))};
  CHECK(removedVolumePerSlice(carve, Vec3(0, 0, 0), slices, Vec3(0, -1, 0), 0.1) == v);
}
