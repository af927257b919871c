#include "cutting/slicing.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/int_round.h"

namespace terracut {

namespace {
/// Unit vector of `v` with its component along the unit `axis` removed; zero when that is tiny.
Vec3 orthogonalUnit(const Vec3& v, const Vec3& axis, double min_norm) {
  const Vec3 r = v - v.dot(axis) * axis;
  const double n = r.norm();
  return n > min_norm ? Vec3(r / n) : Vec3(Vec3::Zero());
}
}  // namespace

Vec3 slicingWidthAxis(const Vec3& tool_normal, const Vec3& gravity, const Vec3& pose_width_axis,
                      bool* fallback) {
  const double gn = gravity.norm();
  if (!(gn > 0.0) || !std::isfinite(gn)) throw Error("slicing: gravity must be a non-zero vector");
  const Vec3 g = gravity / gn;
  const double nn = tool_normal.norm();
  const Vec3 c = nn > 0.0 ? Vec3(tool_normal.cross(g) / nn) : Vec3(Vec3::Zero());
  if (c.norm() >= kParallelSin) {
    if (fallback) *fallback = false;
    return c.normalized();
  }
  if (fallback) *fallback = true;
  for (const Vec3& candidate : {pose_width_axis, Vec3(Vec3::UnitY()), Vec3(Vec3::UnitX())}) {
    const Vec3 w = orthogonalUnit(candidate, g, 1e-3);
    if (w.squaredNorm() > 0.0) return w;
  }
  return Vec3::UnitY();  // unreachable: UnitX and UnitY cannot both be parallel to g
}

bool refineToolPlane(const std::vector<RemovedSample>& removed, double dx, const Vec3& reference_normal,
                     Vec3& point, Vec3& normal) {
  const double rn = reference_normal.norm();
  if (!(rn > 0.0)) return false;
  const Vec3 n0 = reference_normal / rn;
  constexpr double kCos45 = 0.70710678118654752;
  std::vector<char> keep(removed.size(), 0);
  Vec3 c = Vec3::Zero();
  int count = 0;
  for (size_t q = 0; q < removed.size(); ++q) {
    const RemovedSample& r = removed[q];
    const Vec3 o = r.position - r.tool_point;
    const double on = o.norm();
    // A vertex on the tool's surface (|o| at round-off, e.g. a vertex row on a plate's side
    // face) has no direction to the tool: its o is noise and passed the 45 deg test at
    // random, tilting the flat cut's plane by 1e-5 rad (a sliver slice and depth errors
    // of 5e-5 m).
    if (!(on > 1e-6 * dx) || o.dot(n0) < kCos45 * on) continue;
    if (!(r.value < 0.0f)) continue;  // the vertex's grid value after the carve
    keep[q] = 1;
    c += r.tool_point;
    ++count;
  }
  if (count == 0) return false;
  c /= double(count);
  OuterSum sum;
  for (size_t q = 0; q < removed.size(); ++q) {
    if (!keep[q]) continue;
    const Vec3 d = removed[q].tool_point - c;
    sum.add(d, d);
  }
  Mat3 cov = sum.matrix();
  cov /= double(count);
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);  // ascending eigenvalues
  const Eigen::Vector3d ev = eig.eigenvalues().cwiseMax(0.0);
  point = c;
  // The plane needs a spread (std dev) of a cell in a second direction: a shallow cut gives a
  // strip of points across the width, one or two vertices high, whose normal is noise.
  if (count < 3 || !(std::sqrt(ev(1)) >= dx)) {
    normal = n0;
    return true;
  }
  Vec3 n = eig.eigenvectors().col(0).normalized();
  if (n.dot(n0) < 0.0) n = -n;
  normal = n;
  return true;
}

double SlicingFrame::overlapWidth(int index) const {
  const double lo = std::max(index * slice_width, width_min);
  const double hi = std::min((index + 1) * slice_width, width_max);
  return std::max(0.0, hi - lo);
}

void snapWidthToTool(SlicingFrame& frame, double tool_lo, double tool_hi, double reach) {
  if (frame.count() == 0 || !(tool_lo <= tool_hi)) return;
  // A move below a thousandth of the reach is round-off (the corners of a turned box differ
  // from its side by ~1e-7 m; such a move opened a slice of 2e-7 m width): none is made.
  const double tol = 1e-3 * reach;
  bool moved = false;
  const double up = tool_hi - frame.width_max, down = frame.width_min - tool_lo;
  if (up > tol && up < reach) frame.width_max = tool_hi, moved = true;
  if (down > tol && down < reach) frame.width_min = tool_lo, moved = true;
  if (!moved) return;
  frame.index_min = frame.sliceIndex(frame.width_min);
  frame.index_max = frame.sliceIndex(frame.width_max);
  const double eps = 1e-6 * frame.slice_width;  // as makeSlicingFrame: no slice of round-off width
  while (frame.index_max > frame.index_min && frame.overlapWidth(frame.index_max) <= eps) --frame.index_max;
  while (frame.index_min < frame.index_max && frame.overlapWidth(frame.index_min) <= eps) ++frame.index_min;
}

SlicingFrame makeSlicingFrame(const Vec3& plane_point, const Vec3& plane_normal, const Pose& pose,
                              const Vec3& gravity, double slice_width,
                              const std::vector<RemovedSample>& removed) {
  if (!(slice_width > 0.0) || !std::isfinite(slice_width))
    throw Error("slicing: cutting.slice_width must be positive, got " + std::to_string(slice_width));
  SlicingFrame f;
  f.origin = pose.position;
  f.slice_width = slice_width;
  f.plane_point = plane_point;
  const double nn = plane_normal.norm();
  f.plane_normal = nn > 0.0 ? Vec3(plane_normal / nn) : pose.dirToWorld(Vec3::UnitZ());
  f.width_axis = slicingWidthAxis(f.plane_normal, gravity, pose.dirToWorld(Vec3::UnitX()),
                                  &f.width_fallback);
  f.up = -gravity.normalized();

  // h = +-(w x u): horizontal and in the slicing plane; into the soil the tool faces.
  f.h_axis = f.width_axis.cross(f.up).normalized();
  if (f.h_axis.dot(f.plane_normal) < 0.0) f.h_axis = -f.h_axis;

  // The tool line of every slice: the tool plane cut by the slicing plane, direction w x n_t.
  Vec3 b = f.width_axis.cross(f.plane_normal);
  const double bn = b.norm();
  b = bn > 1e-12 ? Vec3(b / bn) : f.up;  // n_t || w cannot happen: w is built orthogonal to n_t
  const double bu = b.dot(f.up);
  if (bu < -1e-12 || (std::abs(bu) <= 1e-12 && b.dot(f.h_axis) > 0.0)) b = -b;
  f.tool_up = b;

  if (removed.empty()) return f;  // count() == 0
  double lo = 1e300, hi = -1e300;
  for (const RemovedSample& r : removed) {
    const double s = f.sCoordinate(r.tool_point);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  f.width_min = lo;
  f.width_max = hi;
  f.index_min = f.sliceIndex(lo);
  f.index_max = f.sliceIndex(hi);
  // A slice whose overlap with [lo, hi] is only round-off (the blade's side on a slice
  // boundary) is dropped rather than carried as a zero-width slice.
  const double eps = 1e-6 * slice_width;
  while (f.index_max > f.index_min && f.overlapWidth(f.index_max) <= eps) --f.index_max;
  while (f.index_min < f.index_max && f.overlapWidth(f.index_min) <= eps) ++f.index_min;
  return f;
}

std::vector<SliceToolPoints> sliceToolPoints(const SlicingFrame& frame,
                                             const std::vector<RemovedSample>& removed,
                                             double window_half_width) {
  const size_t n = size_t(frame.count());
  std::vector<SliceToolPoints> strip(n), window(n);
  auto add = [&](SliceToolPoints& p, const RemovedSample& r, double t) {
    if (p.count == 0 || t < p.tip_t) {
      p.tip_t = t;
      p.tip_point = r.tool_point;
    }
    p.top_t = p.count == 0 ? t : std::max(p.top_t, t);
    ++p.count;
  };
  // A point's width coordinate s and its position t along the tool line.
  auto st = [&frame](const RemovedSample& r) {
    return std::pair<double, double>(frame.sCoordinate(r.tool_point), (r.tool_point - frame.plane_point).dot(frame.tool_up));
  };
  // A point on a slice boundary, to round-off, belongs to both strips. Where the vertex
  // columns lie on the boundaries (dx = w_s, or w_s a multiple of dx, with the tool origin on a
  // column), the P_t of one column differ in s only by the round-off of the fitted width axis
  // (~1e-15 m, varying along the column), and floor(s / w_s) split the column between the two
  // slices by that round-off: a slice kept only the points above some height, its tip walk
  // (two cells) ended far above the edge. experiments/excavator_cut.json at dx 0.1 m had 258
  // slice-steps more than 1 % shallow (one 0.19 m deep instead of 1.37 m), the step's normal
  // force up to 2.6 % low, and none with the grid moved by half a cell.
  const double tie = 1e-6 * frame.slice_width;
  for (const RemovedSample& r : removed) {
    const auto [s, t] = st(r);
    const int k0 = std::max(frame.index_min, frame.sliceIndex(s - tie));
    const int k1 = std::min(frame.index_max, frame.sliceIndex(s + tie));
    for (int k = k0; k <= k1; ++k) add(strip[size_t(k - frame.index_min)], r, t);
  }
  // A strip narrower than the vertex spacing may hold no point: use its window then (a second
  // pass, only when some strip is empty).
  if (window_half_width <= 0.5 * frame.slice_width ||
      std::none_of(strip.begin(), strip.end(), [](const SliceToolPoints& p) { return p.count == 0; })) {
    return strip;
  }
  // The window is the slice's own overlap with the tool's width, [lo, hi], widened on each side
  // by half a cell (window_half_width - w_s / 2, with the strip's tie): for an interior slice
  // that is |s - midS| < window_half_width, and it always holds a vertex column. An edge slice
  // narrower than w_s (the tool's side snapped into it, snapToToolSides) keeps its window
  // beside the tool; but there the column beyond the side loses volume only in some steps, and
  // the column inside the tool may lie up to a cell from the overlap, so a window still empty
  // is widened to a whole cell, which holds that inside column. Centred on midS, as before,
  // the window of an edge slice a quarter cell wide reached no column in two steps of five: no
  // P_t, no seed, no force (a 0.25 m tine at dx 0.1 m lost a tenth of its force in those steps).
  // Where the inside column itself lost no volume in the step (slices as wide as a cell, one
  // column each, and a column's vertices crossed by the face in four steps of five), a window
  // still empty is widened to two cells: the next column's P_t give the tip walk its start
  // (which then finds the tool's lowest point in the slice's own mid-plane) and the top. A
  // 0.45 m plate rolled -14.6 deg at dx 0.1 m had its deep-corner edge slice without P_t in one
  // step of five, 4 % of the step's force lost.
  const double half_cell = window_half_width - 0.5 * frame.slice_width;
  for (const double widen : {half_cell + tie, 2.0 * half_cell + tie, 4.0 * half_cell + tie}) {
    for (const RemovedSample& r : removed) {
      const auto [s, t] = st(r);
      const int k0 = std::max(frame.index_min, frame.sliceIndex(s - widen));
      const int k1 = std::min(frame.index_max, frame.sliceIndex(s + widen));
      for (int q = k0; q <= k1; ++q) {
        if (strip[size_t(q - frame.index_min)].count > 0) continue;
        const double lo = std::max(q * frame.slice_width, frame.width_min);
        const double hi = std::min((q + 1) * frame.slice_width, frame.width_max);
        if (s > lo - widen && s < hi + widen) add(window[size_t(q - frame.index_min)], r, t);
      }
    }
    bool empty = false;
    for (size_t q = 0; q < n; ++q) {
      if (strip[q].count == 0) strip[q] = window[q];
      empty |= strip[q].count == 0;
    }
    if (!empty) break;
  }
  return strip;
}

Vec3 sliceVelocity(const Vec3& v, const Vec3& omega, const Vec3& origin, const Vec3& at,
                   const Vec3& width_axis) {
  const Vec3 full = v + omega.cross(at - origin);
  return full - full.dot(width_axis) * width_axis;
}

}  // namespace terracut
