// particles/merge.*: the CSG union that returns a particle's volume to the level set adds
// exactly that volume by the grid's estimator.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "levelset/volume.h"
#include "core/error.h"
#include "particles/merge.h"
#include "particle_helpers.h"

using namespace terracut;

namespace {

void checkMerge(VolumeEstimator e, const char* name) {
  CAPTURE(name);
  const double dx = 0.05, h = 0.013;
  auto grid = test::flatGrid(Vec3(-1, -1, -0.5), Vec3(1, 1, 0.5), dx, h);
  const double r = 0.1;
  const double vp = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  double before = totalVolume(*grid, e);
  // Several merges at different spots of the surface, some overlapping earlier ones.
  const Vec3 centres[] = {Vec3(0, 0, h + r), Vec3(0.037, -0.021, h + r), Vec3(0.5, 0.31, h + 0.9 * r),
                          Vec3(-0.41, 0.2, h + 1.2 * r), Vec3(0.02, 0.01, h + 2 * r)};
  for (const Vec3& c : centres) {
    CAPTURE(c.transpose());
    const uint64_t version = grid->version();
    const MergeResult m = mergeSphereVolume(*grid, e, c, vp, 4 * r);
    REQUIRE(m.merged);
    CHECK(grid->version() > version);
    CHECK(m.vertices_changed > 0);
    CHECK(m.radius > 0.5 * r);
    const double after = totalVolume(*grid, e);
    // The estimator's own sum over the grid grows by the particle volume.
    CHECK(std::abs((after - before) - vp) <= 1e-9 * vp);
    // The float storage leaves ~1e-11 of the volume unplaced; it is reported, not lost.
    CHECK(std::abs(m.added - vp) <= 1e-10 * vp);
    CHECK(m.residual == doctest::Approx(vp - m.added).scale(0).epsilon(1e-6));
    CHECK(std::abs(m.residual) <= 1e-10 * vp);
    before = after;
  }
}

}  // namespace

TEST_CASE("merge: the union adds exactly the particle volume (centred estimator)") {
  checkMerge(VolumeEstimator::Centered, "centered");
}

TEST_CASE("merge: the union adds exactly the particle volume (paper Eq. 4)") {
  checkMerge(VolumeEstimator::Paper, "paper");
}

TEST_CASE("merge: values stay in the band and the surface rises under the particle") {
  const double dx = 0.05, h = 0.0;
  auto grid = test::flatGrid(Vec3(-1, -1, -0.5), Vec3(1, 1, 0.5), dx, h);
  const double r = 0.1;
  const double vp = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const MergeResult m = mergeSphereVolume(*grid, VolumeEstimator::Centered, Vec3(0, 0, r), vp, 4 * r);
  REQUIRE(m.merged);
  const Vec3i d = grid->dims();
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) {
        const float f = grid->get(i, j, k);
        REQUIRE(f >= -float(dx));
        REQUIRE(f <= float(dx));
      }
  // The vertex just above the old surface under the particle's centre is soil now.
  const int ic = int(std::lround(1.0 / dx)), kc = int(std::lround((0.5 + 0.05) / dx));
  CHECK(grid->get(ic, ic, kc) < 0.0f);
  // Far away nothing changed.
  CHECK(grid->get(2, 2, kc) == doctest::Approx(0.05).scale(0));
}

TEST_CASE("merge: a sphere that cannot take the volume changes nothing") {
  const double dx = 0.05;
  auto grid = test::flatGrid(Vec3(-1, -1, -0.5), Vec3(1, 1, 0.5), dx, 0.0);
  const uint64_t version = grid->version();
  // Deep inside the soil: the union adds nothing.
  const MergeResult m = mergeSphereVolume(*grid, VolumeEstimator::Centered, Vec3(0, 0, -0.3), 1e-3, 0.1);
  CHECK_FALSE(m.merged);
  CHECK(grid->version() == version);
  CHECK_THROWS_AS(mergeSphereVolume(*grid, VolumeEstimator::Centered, Vec3(0, 0, 0), -1.0, 0.1), Error);
}
