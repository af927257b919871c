// particles/surcharge.*: wedge footprints, Q per slice, removed volume per slice.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

#include "particles/surcharge.h"
#include "particle_helpers.h"

using namespace terracut;

namespace {
/// A removed vertex of volume v [m^3] whose tool point lies at (1, y, 0) [m].
void addRemoved(CarveResult& carve, double y, double v) {
  RemovedSample r;
  r.vertex = Vec3i::Zero();
  r.position = Vec3::Zero();
  r.tool_point = Vec3(1.0, y, 0.0);
  r.volume = v;
  carve.removed.push_back(r);
}
}  // namespace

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
  auto add = [&](double y, double v) { addRemoved(carve, y, v); };
  add(0.05, 1.0);
  add(0.09, 2.0);
  add(-0.01, 4.0);
  add(0.25, 8.0);
  const auto v = removedVolumePerSlice(carve, Vec3(0, 0, 0), Vec3(0, 1, 0), 0.1);
  CHECK(v.at(0) == 3.0);
  CHECK(v.at(-1) == 4.0);
  CHECK(v.at(2) == 8.0);
  CHECK(v.size() == 3);
  // w from the slice records: u x h, with h = +x and u = +z, is +y (the fallback -y unused).
  const std::vector<SliceRecord> slices = {test::sliceAlong(-1, Vec3(0, -0.05, 0), Vec3(1, -0.05, 0)),
                                           test::sliceAlong(0, Vec3(0, 0.05, 0), Vec3(1, 0.05, 0)),
                                           test::sliceAlong(1, Vec3(0, 0.15, 0), Vec3(1, 0.15, 0)),
                                           test::sliceAlong(2, Vec3(0, 0.25, 0), Vec3(1, 0.25, 0))};
  CHECK(removedVolumePerSlice(carve, Vec3(0, 0, 0), slices, Vec3(0, -1, 0), 0.1) == v);
}

TEST_CASE("surcharge: with the step's slices, removed volume outside them goes to the nearest one") {
  // A 1 m blade in slices of 0.1 m spans indices -5..4; a tool point on its +w side face has
  // s = +0.5 and floor(s / w_s) = 5, a slice the frame does not make (zero width): its volume
  // waited in a reservoir no wedge spawned from (5.4 % of the removed soil at 0.4 s).
  CarveResult carve;
  auto add = [&](double y, double v) { addRemoved(carve, y, v); };
  add(0.5, 1.0);    // the +w side face: index 5
  add(0.45, 2.0);   // index 4
  add(-0.5, 4.0);   // the -w side face: index -5, a slice
  add(-0.51, 8.0);  // index -6 (a point just past the side): the nearest slice, -5
  std::vector<SliceRecord> slices;
  for (int k = -5; k <= 4; ++k) slices.push_back(test::sliceAlong(k, Vec3(0, 0.1 * k + 0.05, 0), Vec3(1, 0.1 * k + 0.05, 0)));
  const auto v = removedVolumePerSlice(carve, Vec3(0, 0, 0), slices, Vec3(0, 1, 0), 0.1);
  CHECK(v.size() == 2);
  CHECK(v.at(4) == 3.0);
  CHECK(v.at(-5) == 12.0);
  // Without records (no frame) the indices stay as they are.
  const auto raw = removedVolumePerSlice(carve, Vec3(0, 0, 0), Vec3(0, 1, 0), 0.1);
  CHECK(raw.at(5) == 1.0);
  CHECK(raw.at(-6) == 8.0);
}

// ---- issue 12: load profiles along L, the filter, the column-weight bound, edge strips ----

TEST_CASE("surcharge profiles: contacts binned along L per slice, per the strip's width") {
  const std::vector<SliceRecord> slices = {test::sliceAlong(0, Vec3(0, 0.25, 0), Vec3(1, 0.25, 0)),
                                           test::sliceAlong(1, Vec3(0, 0.75, 0), Vec3(1, 0.75, 0))};
  std::vector<TerrainContact> c = {
      {Vec3(0.30, 0.25, 0), Vec3(5, 0, -100)},   // slice 0, bin 1 (bin 0.25 m)
      {Vec3(1.60, 0.30, 0), Vec3(0, 0, -1000)},  // slice 0, beyond the wedge segment but within reach
      {Vec3(0.10, 0.70, 0), Vec3(0, 0, -10)},    // slice 1, bin 0
      {Vec3(2.60, 0.25, 0), Vec3(0, 0, -7)},     // beyond the reach of 2.5 m
  };
  const auto p = surchargeProfiles(c, slices, 0.5, Vec3(0, 0, -9.81), 2.5, 0.25);
  REQUIRE(p.size() == 2);
  const SurchargeProfile& p0 = p.at(0);
  CHECK(p0.cumulative.size() == 11);
  CHECK(std::abs(p0.load(0.25)) <= 1e-9);
  CHECK(p0.load(0.5) == doctest::Approx(200.0).scale(0));   // 100 N over 0.5 m of width
  CHECK(p0.load(0.375) == doctest::Approx(100.0).scale(0));  // uniform within its bin
  CHECK(p0.total() == doctest::Approx(2200.0).scale(0));
  CHECK(p.at(1).total() == doctest::Approx(20.0).scale(0));
}

TEST_CASE("surcharge: an edge slice collects over its clipped strip and divides by its clipped width") {
  // Slice 3 of a blade whose submerged width ends 0.03 m into it: width 0.03 m, centred
  // 0.035 m below the mid-plane (strip_offset = -0.035).
  SliceRecord s = test::sliceAlong(3, Vec3(0, 0.35, 0), Vec3(1, 0.35, 0));
  s.width = 0.03;
  s.strip_offset = -0.035;
  const std::vector<SliceRecord> slices = {s};
  const std::vector<TerrainContact> c = {
      {Vec3(0.5, 0.31, 0), Vec3(0, 0, -3)},   // inside the clipped strip [0.30, 0.33]
      {Vec3(0.5, 0.36, 0), Vec3(0, 0, -50)},  // inside the full strip, outside the clipped one
  };
  const auto q = surchargePerSlice(c, slices, 0.1, Vec3(0, 0, -9.81));
  CHECK(q.at(3) == doctest::Approx(3.0 / 0.03).scale(0));
  const auto p = surchargeProfiles(c, slices, 0.1, Vec3(0, 0, -9.81), 2.0, 0.1);
  CHECK(p.at(3).total() == doctest::Approx(3.0 / 0.03).scale(0));
}

TEST_CASE("surcharge filter: an exponential average that conserves the impulse, tau = 0 passes through") {
  const double dt = 0.01, tau = 0.1;
  SurchargeFilter filter(tau);
  auto profile = [](double load) {
    SurchargeProfile p;
    p.bin = 0.1;
    p.cumulative = {0.0, load, load};
    return p;
  };
  // A 1000 N/m spike for one step, then nothing: the filtered impulse equals 1000 dt.
  double impulse = 0.0, peak = 0.0;
  for (int k = 0; k < 400; ++k) {
    const auto out = filter.update({{0, profile(k == 0 ? 1000.0 : 0.0)}}, dt);
    impulse += out.at(0).total() * dt;
    peak = std::max(peak, out.at(0).total());
  }
  CHECK(impulse == doctest::Approx(1000.0 * dt).scale(0).epsilon(1e-9));
  CHECK(peak == doctest::Approx(1000.0 * (1.0 - std::exp(-dt / tau))).scale(0).epsilon(1e-12));
  // A constant input is reached (unit DC gain).
  SurchargeFilter f2(tau);
  double last = 0.0;
  for (int k = 0; k < 400; ++k) last = f2.update({{5, profile(300.0)}}, dt).at(5).total();
  CHECK(last == doctest::Approx(300.0).scale(0).epsilon(1e-6));
  SurchargeFilter none(0.0);
  CHECK(none.update({{1, profile(42.0)}}, dt).at(1).total() == 42.0);
  CHECK_THROWS(SurchargeFilter(-1.0));
}

TEST_CASE("surcharge lower bound: a bin whose contacts pull on the surface carries nothing") {
  // One slice along +x; bins of 0.5 m. Bin 0: a particle squeezed against a steep face slides
  // up it, its friction lifting the face (+30 N up, 50 N along x); bin 1: 20 N down and 5 N
  // up (a net 15 N down); bin 2: a resting particle's 40 N. Strip width 0.5 m: loads / 0.5.
  const std::vector<SliceRecord> slices = {test::sliceAlong(0, Vec3(0, 0.25, 0), Vec3(2, 0.25, 0))};
  const std::vector<TerrainContact> c = {
      {Vec3(0.2, 0.25, 0), Vec3(50, 0, 30)},
      {Vec3(0.6, 0.25, 0), Vec3(0, 0, -20)},
      {Vec3(0.7, 0.3, 0), Vec3(0, 0, 5)},
      {Vec3(1.2, 0.2, 0), Vec3(0, 0, -40)},
  };
  auto p = surchargeProfiles(c, slices, 0.5, Vec3(0, 0, -9.81), 1.5, 0.5);
  REQUIRE(p.at(0).cumulative.size() == 4);
  CHECK(p.at(0).load(0.5) == doctest::Approx(-60.0).scale(0));  // measured: the face is pulled
  CHECK(p.at(0).total() == doctest::Approx(50.0).scale(0));     // (-30 + 15 + 40) / 0.5
  boundBelowByZero(&p);
  const SurchargeProfile& q = p.at(0);
  CHECK(q.load(0.5) == 0.0);                                   // bin 0 pulls: no load
  CHECK(q.load(1.0) == doctest::Approx(30.0).scale(0));         // bin 1's net 15 N down
  CHECK(q.total() == doctest::Approx(110.0).scale(0));          // (15 + 40) / 0.5
  for (size_t k = 1; k < q.cumulative.size(); ++k) CHECK(q.cumulative[k] >= q.cumulative[k - 1]);
  // A profile without a pulling bin is unchanged, bit for bit.
  std::map<int, SurchargeProfile> same;
  same[4].bin = 0.5;
  same[4].cumulative = {0.0, 0.1, 0.1 + 0.2, 0.1 + 0.2 + 0.3};
  const std::vector<double> before = same[4].cumulative;
  boundBelowByZero(&same);
  CHECK(same.at(4).cumulative == before);
}

TEST_CASE("surcharge bound: no slice carries more than the weight of the column above its footprint") {
  const std::vector<SliceRecord> slices = {test::sliceAlong(0, Vec3(0, 0.25, 0), Vec3(1, 0.25, 0)),
                                           test::sliceAlong(1, Vec3(0, 0.75, 0), Vec3(1, 0.75, 0))};
  // Two particles of 10 N above slice 0 (one in the air), none above slice 1.
  const std::vector<Vec3> centres = {Vec3(0.4, 0.3, 0.1), Vec3(0.6, 0.2, 1.5), Vec3(3.0, 0.25, 0.1)};
  const auto w = columnWeightPerSlice(centres, 10.0, slices, 0.5, Vec3(0, 0, -9.81), 2.5);
  CHECK(w.at(0) == doctest::Approx(40.0).scale(0));  // 20 N over 0.5 m
  CHECK(w.at(1) == 0.0);
  std::map<int, SurchargeProfile> p;
  p[0].bin = p[1].bin = 0.5;
  p[0].cumulative = {0.0, 60.0, 100.0};  // a landing spike: 2.5 x the column's weight
  p[1].cumulative = {0.0, 5.0, 5.0};
  boundByColumnWeight(&p, w);
  CHECK(p.at(0).total() == doctest::Approx(40.0).scale(0));
  CHECK(p.at(0).load(0.5) == doctest::Approx(24.0).scale(0));  // scaled, shape kept
  CHECK(p.at(1).total() == 0.0);
}
