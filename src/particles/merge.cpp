#include "particles/merge.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace terracut {

namespace {

struct Candidate {
  int i, j, k;
  float f_old;   ///< stored value before the merge [m]
  double dist;   ///< distance from the vertex to the sphere centre [m]
  float f_new;   ///< value after the merge [m]
};

/// Range of f over which vertexVolume is linear with slope -dx^2 (volume.h): Eq. 4 on
/// [-dx, 0], the centred fraction on [-dx/2, dx/2].
void linearRange(VolumeEstimator e, double dx, double& lo, double& hi) {
  if (e == VolumeEstimator::Paper) {
    lo = -dx;
    hi = 0.0;
  } else {
    lo = -0.5 * dx;
    hi = 0.5 * dx;
  }
}

}  // namespace

MergeResult mergeSphereVolume(SparseGrid& grid, VolumeEstimator estimator, const Vec3& centre,
                              double volume, double max_radius) {
  if (!(volume > 0.0)) throw Error("mergeSphereVolume: volume must be > 0, got " + std::to_string(volume));
  if (!(max_radius > 0.0))
    throw Error("mergeSphereVolume: max_radius must be > 0, got " + std::to_string(max_radius));
  const double dx = grid.dx();
  MergeResult result;
  result.target = volume;

  // Vertices the sphere of radius max_radius can lower: |p - c| - max_radius < f_old.
  std::vector<Candidate> cand;
  const Vec3 lo_w = centre.array() - (max_radius + dx);
  const Vec3 hi_w = centre.array() + (max_radius + dx);
  Vec3i lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, int(std::floor((lo_w[a] - grid.origin()[a]) / dx)));
    hi[a] = std::min(grid.dims()[a] - 1, int(std::ceil((hi_w[a] - grid.origin()[a]) / dx)));
  }
  for (int k = lo.z(); k <= hi.z(); ++k)
    for (int j = lo.y(); j <= hi.y(); ++j)
      for (int i = lo.x(); i <= hi.x(); ++i) {
        const float f = grid.get(i, j, k);
        const double dist = (grid.position(i, j, k) - centre).norm();
        if (dist - max_radius < double(f)) cand.push_back({i, j, k, f, dist, f});
      }
  if (cand.empty()) return result;

  // Volume added by the union with radius R, exactly as the float grid will store it.
  auto added = [&](double R, bool keep) {
    double sum = 0.0;
    for (Candidate& c : cand) {
      const float s = float(std::clamp(c.dist - R, -dx, dx));
      const float fn = std::min(c.f_old, s);
      if (keep) c.f_new = fn;
      sum += vertexVolume(fn, dx, estimator) - vertexVolume(c.f_old, dx, estimator);
    }
    return sum;
  };

  if (added(max_radius, false) < volume) return result;
  // Bisection: added(-dx) = 0 <= volume <= added(max_radius); converge to adjacent doubles.
  double r_lo = -dx, r_hi = max_radius;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (r_lo + r_hi);
    if (!(mid > r_lo && mid < r_hi)) break;
    if (added(mid, false) <= volume)
      r_lo = mid;
    else
      r_hi = mid;
  }
  double got = added(r_lo, true);
  result.radius = r_lo;

  // Remove the float-storage residual on the vertex with the finest float spacing (smallest
  // |f|) that stays inside the estimator's linear range, where dV = -dx^2 df exactly.
  double range_lo, range_hi;
  linearRange(estimator, dx, range_lo, range_hi);
  for (int pass = 0; pass < 3; ++pass) {
    const double residual = volume - got;
    if (residual == 0.0) break;
    const double df = -residual / (dx * dx);
    int best = -1;
    for (int n = 0; n < int(cand.size()); ++n) {
      const double f = cand[n].f_new;
      if (f < range_lo || f > range_hi || f + df < range_lo || f + df > range_hi) continue;
      // Prefer vertices the union already changed; among them the smallest |f|.
      const bool changed = cand[n].f_new != cand[n].f_old;
      if (best < 0) {
        best = n;
        continue;
      }
      const bool best_changed = cand[best].f_new != cand[best].f_old;
      if (changed != best_changed) {
        if (changed) best = n;
        continue;
      }
      if (std::abs(f) < std::abs(double(cand[best].f_new))) best = n;
    }
    if (best < 0) break;
    Candidate& c = cand[best];
    const double before = vertexVolume(c.f_new, dx, estimator);
    c.f_new = float(double(c.f_new) + df);
    got += vertexVolume(c.f_new, dx, estimator) - before;
  }

  // Write, and measure what was written (the grid's own values, so the caller's budget and
  // the estimator agree to the last bit of this sum).
  double sum = 0.0;
  for (const Candidate& c : cand) {
    if (c.f_new == c.f_old) continue;
    grid.set(c.i, c.j, c.k, c.f_new);
    const float stored = grid.get(c.i, c.j, c.k);
    sum += vertexVolume(stored, dx, estimator) - vertexVolume(c.f_old, dx, estimator);
    ++result.vertices_changed;
  }
  result.merged = true;
  result.added = sum;
  result.residual = volume - sum;
  return result;
}

}  // namespace terracut
