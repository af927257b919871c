// The incremental soil volume (src/levelset/volume_tracker.*) against closed forms: a flat
// plane's column sums, and the exact change when a region of full soil vertices becomes air;
// after every change it equals a from-scratch sum (totalVolume) and a fresh tracker.
#include <doctest/doctest.h>

#include <cmath>

#include "levelset/terrain.h"
#include "levelset/volume.h"
#include "levelset/volume_tracker.h"

using namespace terracut;

namespace {

double relErr(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

// Soil below z = h with the exact SDF clamped to the band: the column of vertices z_k holds
// sum_k clamp(-(z_k - h)/dx, 0, 1) = (h - z_0)/dx cells for Eq. 4 ("paper") and
// sum_k clamp(1/2 - (z_k - h)/dx, 0, 1) = (h - z_0)/dx + 1/2 for the centred fraction, when
// h lies more than dx inside the grid's z range.
double planeVolume(const SparseGrid& g, double h, VolumeEstimator e) {
  const double dx = g.dx();
  const double cells = (h - g.origin().z()) / dx + (e == VolumeEstimator::Centered ? 0.5 : 0.0);
  return double(g.dims().x()) * g.dims().y() * cells * dx * dx * dx;
}

}  // namespace

TEST_CASE("the tracked volume of a flat plane is the closed form, for both estimators") {
  for (const VolumeEstimator e : {VolumeEstimator::Paper, VolumeEstimator::Centered}) {
    for (const double h : {0.02, 0.07, -0.31}) {
      CAPTURE(h);
      SparseGrid g(Vec3(-1, -1, -1), Vec3(1, 1, 1), 0.1);
      fillGrid(g, *makePlaneTerrain(h));
      const VolumeTracker t(g, e);
      // float storage of the signed distance: ~1e-8 m per surface vertex.
      CHECK(relErr(t.total(), planeVolume(g, h, e)) < 1e-6);
    }
  }
}

TEST_CASE("update() follows a change exactly: removed full-soil vertices take dx^3 each") {
  for (const VolumeEstimator e : {VolumeEstimator::Paper, VolumeEstimator::Centered}) {
    SparseGrid g(Vec3(-1, -1, -1), Vec3(1, 1, 1), 0.1);
    fillGrid(g, *makePlaneTerrain(0.02));
    VolumeTracker t(g, e);
    const double before = t.total();
    const double dx = g.dx();
    // Vertices at least 2 dx below the surface hold exactly one cell of soil each.
    int changed = 0;
    for (int i = 3; i < 9; ++i)
      for (int j = 5; j < 12; ++j)
        for (int k = 2; k < 6; ++k) {
          REQUIRE(g.position(i, j, k).z() < 0.02 - 2 * dx);
          g.set(i, j, k, float(dx));  // air
          ++changed;
        }
    const double after = t.update(g);
    CHECK(relErr(before - after, changed * dx * dx * dx) < 1e-9);
    CHECK(relErr(after, totalVolume(g, e)) < 1e-12);
    CHECK(relErr(after, VolumeTracker(g, e).total()) < 1e-12);
    // No change, same total.
    CHECK(t.update(g) == after);
  }
}

TEST_CASE("a uniform soil block holds the volume of the values get() reads there: turning it dense moves none") {
  // float(0.08) < 0.08 (Eq. 4's fraction -f / dx of a full soil vertex is then 1 - 2.2e-8),
  // float(0.1) > 0.1 and float(0.05) > 0.05 (the fraction is clamped to 1).
  for (const double dx : {0.08, 0.1, 0.05}) {
    for (const VolumeEstimator e : {VolumeEstimator::Paper, VolumeEstimator::Centered}) {
      CAPTURE(dx);
      CAPTURE(int(e));
      SparseGrid g(Vec3(-1, -1, -1), Vec3(1, 1, 1.2), dx);
      fillGrid(g, *makePlaneTerrain(0.9));
      VolumeTracker t(g, e);
      CHECK(relErr(t.total(), totalVolume(g, e)) < 1e-12);
      // One vertex of a uniform soil block becomes air: the block turns dense, the other 511
      // keep their value, so the total falls by that one vertex's volume.
      const int i = 1, j = 1, k = 1;
      REQUIRE(g.blockState(0, 0, 0) == SparseGrid::BlockState::Soil);
      const double before = t.total();
      const double vertex = vertexVolume(g.get(i, j, k), dx, e);
      g.set(i, j, k, float(dx));
      REQUIRE(g.blockState(0, 0, 0) == SparseGrid::BlockState::Dense);
      const double after = t.update(g);
      CHECK(std::abs((before - after) - vertex) < 1e-12 * before);
      CHECK(relErr(after, totalVolume(g, e)) < 1e-12);
    }
  }
}
