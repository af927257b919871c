// Soil volume of the grid (src/levelset/volume.*): Eq. 4 of the paper ("paper") and the
// centred cell fraction ("centered", the default), against the analytic soil volume inside
// the vertex-cell domain (each vertex owns the cube of side dx centred on it).
#include <doctest/doctest.h>

#include <cmath>
#include <vector>
#include <cstdio>

#include "levelset/terrain.h"
#include "levelset/volume.h"

using namespace terracut;

namespace {

// Soil below the plane through (0, 0, h0) that rises along +x at angle theta; exact SDF.
class TiltedPlane final : public Terrain {
 public:
  TiltedPlane(double h0, double theta) : h0_(h0), n_(-std::sin(theta), 0.0, std::cos(theta)), t_(std::tan(theta)) {}
  double sdf(const Vec3& p) const override { return n_.dot(p - Vec3(0, 0, h0_)); }
  double height(double x) const { return h0_ + t_ * x; }

 private:
  double h0_;
  Vec3 n_;
  double t_;
};

struct CellDomain {
  Vec3 lo, hi;  ///< union of the vertex cells [m]
};
CellDomain cellDomain(const SparseGrid& g) {
  const double h = 0.5 * g.dx();
  const Vec3 top = g.position(g.dims().x() - 1, g.dims().y() - 1, g.dims().z() - 1);
  return {g.origin() - Vec3::Constant(h), top + Vec3::Constant(h)};
}

// Exact soil volume below the tilted plane inside the domain (the plane stays within the
// domain's z range over its x range, checked by the caller).
double exactTiltedVolume(const CellDomain& d, double h0, double theta) {
  const double t = std::tan(theta);
  const double lx = d.hi.x() - d.lo.x(), ly = d.hi.y() - d.lo.y();
  return ly * ((h0 - d.lo.z()) * lx + t * 0.5 * (d.hi.x() * d.hi.x() - d.lo.x() * d.lo.x()));
}

}  // namespace

TEST_CASE("volume: totalVolume equals the per-vertex sum, partial blocks included") {
  // 23 x 13 x 19 vertices: partial blocks on every far face.
  SparseGrid g(Vec3(0, 0, 0), Vec3(1.1, 0.6, 0.9), 0.05);
  REQUIRE(g.dims() == Vec3i(23, 13, 19));
  fillGrid(g, *makeDomeTerrain(0.31, Vec2(0.5, 0.3), 0.4, 0.2));
  for (VolumeEstimator e : {VolumeEstimator::Paper, VolumeEstimator::Centered}) {
    double brute = 0.0;
    for (int k = 0; k < g.dims().z(); ++k)
      for (int j = 0; j < g.dims().y(); ++j)
        for (int i = 0; i < g.dims().x(); ++i) brute += vertexVolume(g.get(i, j, k), g.dx(), e);
    CHECK(totalVolume(g, e) == doctest::Approx(brute).scale(0).epsilon(1e-12));
  }
  // Uniform soil everywhere: exactly the vertex count times dx^3 for both estimators.
  SparseGrid s(Vec3(0, 0, 0), Vec3(1.1, 0.6, 0.9), 0.05);
  fillGrid(s, *makePlaneTerrain(10.0));
  CHECK(s.denseBlockCount() == 0);
  const double cells = 23.0 * 13 * 19;
  // (-dx is stored as a float: Eq. 4's fraction is float(dx)/dx, within 1e-7 of a cell.)
  CHECK(totalVolume(s, VolumeEstimator::Centered) == doctest::Approx(cells * 0.05 * 0.05 * 0.05).scale(0).epsilon(1e-12));
  CHECK(totalVolume(s, VolumeEstimator::Paper) == doctest::Approx(cells * 0.05 * 0.05 * 0.05).scale(0).epsilon(1e-7));
  // Compaction changes no volume.
  const double before = totalVolume(g, VolumeEstimator::Paper);
  g.compact();
  CHECK(totalVolume(g, VolumeEstimator::Paper) == before);
}

TEST_CASE("volume: horizontal plane, centred estimator exact, Eq. 4 short by dx/2 per unit area") {
  const double dx = 0.05;
  // Height offsets across one cell, including a vertex plane and a cell face.
  for (double frac : {0.0, 0.13, 0.25, 0.5, 0.77, 0.999}) {
    CAPTURE(frac);
    SparseGrid g(Vec3(0, 0, -1), Vec3(1.5, 1.2, 1), dx);
    const double h = 0.1 + frac * dx;
    fillGrid(g, *makePlaneTerrain(h));
    const CellDomain d = cellDomain(g);
    const double area = (d.hi.x() - d.lo.x()) * (d.hi.y() - d.lo.y());
    const double exact = area * (h - d.lo.z());
    const double vc = totalVolume(g, VolumeEstimator::Centered);
    const double vp = totalVolume(g, VolumeEstimator::Paper);
    CHECK(std::abs(vc - exact) / exact < 1e-6);
    // Eq. 4 ramps from 0 at the surface to a full cell at depth dx: exactly dx/2 missing.
    const double deficit_per_area = (exact - vp) / area;
    CHECK(deficit_per_area / (0.5 * dx) == doctest::Approx(1.0).scale(0).epsilon(1e-5));
  }
}

TEST_CASE("volume: planes tilted at 0/10/20/30 deg") {
  const double dx = 0.05;
  for (double deg : {0.0, 10.0, 20.0, 30.0}) {
    CAPTURE(deg);
    const double theta = deg * M_PI / 180.0;
    SparseGrid g(Vec3(0, 0, -1.5), Vec3(2.0, 1.03, 1.5), dx);
    const double h0 = -0.6123;
    TiltedPlane plane(h0, theta);
    fillGrid(g, plane);
    const CellDomain d = cellDomain(g);
    REQUIRE(plane.height(d.hi.x()) < d.hi.z() - 2 * dx);
    const double exact = exactTiltedVolume(d, h0, theta);
    const double area_xy = (d.hi.x() - d.lo.x()) * (d.hi.y() - d.lo.y());
    const double surface = area_xy / std::cos(theta);
    const double vc = totalVolume(g, VolumeEstimator::Centered);
    const double vp = totalVolume(g, VolumeEstimator::Paper);
    const double rel_c = (vc - exact) / exact;
    // Error of the centred estimator as an equivalent surface offset, in units of dx.
    const double offset_c = (vc - exact) / surface / dx;
    // Eq. 4's documented under-count: dx/2 per unit of surface area (ratio 1).
    const double ratio_p = (exact - vp) / surface / (0.5 * dx);
    MESSAGE("tilt " << deg << " deg: centered rel err " << rel_c << " (" << offset_c
                    << " dx of surface offset), paper deficit / (dx/2 * area) = " << ratio_p);
    CHECK(std::abs(rel_c) < 1e-4);
    CHECK(std::abs(offset_c) < 0.002);
    CHECK(ratio_p == doctest::Approx(1.0).scale(0).epsilon(0.005));
  }
}

TEST_CASE("volume: dome (plane + spherical cap) against the analytic volume, second-order convergence") {
  // The centred estimator is exact for a plane; on the curved cap and at the rim's crease its
  // error comes from the linear interpolation of the distance across a cell, O(dx^2). A
  // convergence ratio instead of a bound tuned to one run. One halving alone is noisy here:
  // the rim (a circle with a 41 deg crease) aliases with the grid, and the measured ratios
  // per halving are 2.8, 5.3, 2.6 (errors 0.195 %, 0.070 %, 0.013 %, 0.0051 % of the cap at
  // dx = 0.1 / 0.05 / 0.025 / 0.0125). Over two halvings (dx -> dx/4) a second-order error
  // falls 16-fold; it must fall at least 9-fold (3 per halving on average).
  const double h = 0.0, r = 0.8, H = 0.3;
  const double R = (r * r + H * H) / (2 * H);
  const double cap = M_PI * H * H * (3 * R - H) / 3.0;
  std::vector<double> err;
  for (double dx : {0.1, 0.05, 0.025, 0.0125}) {
    CAPTURE(dx);
    SparseGrid g(Vec3(-1.2, -1.2, -0.5), Vec3(1.2, 1.2, 0.5), dx);
    fillGrid(g, *makeDomeTerrain(h, Vec2(0.0, 0.0), r, H));
    const CellDomain d = cellDomain(g);
    const double exact = (d.hi.x() - d.lo.x()) * (d.hi.y() - d.lo.y()) * (h - d.lo.z()) + cap;
    const double vc = totalVolume(g, VolumeEstimator::Centered);
    // Relative to the cap, the part that depends on the curved surface.
    const double rel_cap = (vc - exact) / cap;
    MESSAGE("dome dx = " << dx << ": centered error " << rel_cap * 100 << " % of the cap volume");
    err.push_back(std::abs(rel_cap));
  }
  CHECK(err[0] / err[2] >= 9.0);
  CHECK(err[1] / err[3] >= 9.0);
}
