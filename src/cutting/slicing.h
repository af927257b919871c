// Slicing the submerged tool into parallel 2D wedges (paper, "Discretisation of the Model";
// docs/model.md section 2 steps 4-5 and section 3).
//
// The tool normal n_t and gravity g span the slicing plane; its normal is the width axis
// w = normalize(n_t x g). Slices are the strips [k w_s, (k+1) w_s) of the coordinate
// s = (x - tool origin) . w, so a slice keeps its index k while the tool moves and turns
// (the FEE's previous beta and the particles' surcharge are keyed by k).
//
// Choices where the paper is silent (documented in docs/model.md sections 2-3 as well):
// - Fallback width axis: when |n_t x g| < kParallelSin |g| (the tool face within ~1.15 deg of
//   horizontal) w is the pose's width axis (local +x) with its component along g removed.
//   (That cannot vanish for a valid pose, whose width axis is orthogonal to its normal; if it
//   does, w is the horizontal axis closest to world +y, so the result is always defined.)
// - Slice frame: u = -g/|g|; h = +-(w x u), the sign chosen so that h . n_t >= 0 (h points
//   from the tool into the soil it faces); the tool line direction is b = +-(w x n_t),
//   oriented up (b . u > 0; ties: b . h <= 0, i.e. leaning back from the soil).
// - The width a slice contributes is w_s clipped to the submerged width [width_min,
//   width_max] (the extent of P_t along w): the edge slices of a blade whose sides do not fall
//   on slice boundaries count only their overlap, so the total width is the submerged width.
#pragma once

#include <vector>

#include "core/int_round.h"
#include "core/types.h"
#include "levelset/carve.h"
#include "levelset/sparse_grid.h"

namespace terracut {

/// |n_t x g| / |g| below this uses the pose's width axis (sin 1.15 deg).
inline constexpr double kParallelSin = 0.02;

/// Width axis w = normalize(n_t x g) (docs/model.md section 2 step 4), or the fallback above.
/// `fallback` (optional) tells which one was used.
Vec3 slicingWidthAxis(const Vec3& tool_normal, const Vec3& gravity, const Vec3& pose_width_axis,
                      bool* fallback = nullptr);

/// Refine the least-squares tool plane (docs/model.md section 2 step 4) to the points P_t on the face that
/// pushes the soil: a point is kept when its vertex is still soil after the carve
/// (RemovedSample::value < 0, so it lies outside the tool) and the offset from the point to
/// the vertex is within 45 deg of `reference_normal` (the pose's front normal: the vertex is
/// in front of that face). It reads no grid value (docs/performance.md).
/// Vertices inside the tool (carved to air) take their closest point on whichever face is
/// nearest, the back face of a plate thinner than dx included, and the plate's edge faces have
/// offsets across the normal: both would tilt the plane, by about 2 deg for a 0.05 m plate at
/// dx = 0.05 m. On return `point` is the centroid of the kept points and `normal` their
/// least-squares normal (oriented like the reference), or the reference itself when the kept
/// points' standard deviation in their second direction is below dx (a face less than about
/// 3.5 dx high, e.g. a shallow cut: a strip of a few vertices plus the edge, whose fitted
/// normal is noise). Returns false, leaving both unchanged, when
/// no point is kept.
bool refineToolPlane(const std::vector<RemovedSample>& removed, double dx, const Vec3& reference_normal,
                     Vec3& point, Vec3& normal);

/// The frame shared by every slice of one step.
struct SlicingFrame {
  Vec3 origin = Vec3::Zero();        ///< tool origin (pose position) [m]: s = 0, torque centre
  Vec3 width_axis = Vec3::UnitY();   ///< w, unit
  Vec3 up = Vec3::UnitZ();           ///< u = -g/|g|
  Vec3 h_axis = Vec3::UnitX();       ///< horizontal, from the tool into the soil
  Vec3 plane_point = Vec3::Zero();   ///< p_t [m]
  Vec3 plane_normal = Vec3::UnitX(); ///< n_t, unit, the tool's front side
  Vec3 tool_up = Vec3::UnitZ();      ///< b: unit direction of the tool line, up
  double slice_width = 0.1;          ///< w_s [m]
  double width_min = 0.0;            ///< extent of P_t along w, s coordinates [m]
  double width_max = 0.0;
  int index_min = 0;                 ///< slices index_min..index_max (inclusive)
  int index_max = -1;
  bool width_fallback = false;       ///< w came from the pose (n_t nearly parallel to g)

  int count() const { return index_max >= index_min ? index_max - index_min + 1 : 0; }
  double sCoordinate(const Vec3& x) const { return (x - origin).dot(width_axis); }  ///< [m]
  int sliceIndex(double s) const { return floorInt(s / slice_width); }  ///< floor(s / w_s)
  double midS(int index) const { return (index + 0.5) * slice_width; }  ///< mid-plane s [m]
  /// Point of the slice's mid-plane that is the origin of its 2D coordinates [m].
  Vec3 midOrigin(int index) const { return origin + midS(index) * width_axis; }
  /// World point -> slice (h, u) coordinates [m] (the w component is dropped).
  Vec2 to2D(int index, const Vec3& x) const {
    const Vec3 r = x - midOrigin(index);
    return Vec2(r.dot(h_axis), r.dot(up));
  }
  /// Slice (h, u) -> world point on the slice's mid-plane [m].
  Vec3 to3D(int index, const Vec2& p) const { return midOrigin(index) + p.x() * h_axis + p.y() * up; }
  /// Slice (h, u) direction -> world direction.
  Vec3 dirTo3D(const Vec2& d) const { return d.x() * h_axis + d.y() * up; }
  Vec2 dirTo2D(const Vec3& d) const { return Vec2(d.dot(h_axis), d.dot(up)); }
  /// Width of slice `index` that lies inside [width_min, width_max] [m].
  double overlapWidth(int index) const;
  /// Signed distance of a point to the tool plane, positive in front (into the soil) [m].
  double planeDistance(const Vec3& x) const { return (x - plane_point).dot(plane_normal); }
  /// Coordinate of a point along the tool line b from p_t, as the tool points' t [m].
  double lineCoordinate(const Vec3& x) const { return (x - plane_point).dot(tool_up); }
  /// sCoordinate(Vec3(x, y, z)) and planeDistance(Vec3(x, y, z)) from the components, bit for
  /// bit: Eigen's 3-vector dot sums (p0 + p1) + p2, and so do these (tests/cutting/
  /// test_slicing.cpp). For the slope march's cells, where building the Vec3 cost a
  /// store-forwarding stall per cell (docs/performance.md "Store-forwarding stalls").
  double sCoordinate(double x, double y, double z) const {
    return ((x - origin.x()) * width_axis.x() + (y - origin.y()) * width_axis.y()) +
           (z - origin.z()) * width_axis.z();
  }
  double planeDistance(double x, double y, double z) const {
    return ((x - plane_point.x()) * plane_normal.x() + (y - plane_point.y()) * plane_normal.y()) +
           (z - plane_point.z()) * plane_normal.z();
  }
};

/// The submerged width at the tool's sides (docs/model.md, of that name): the extent of P_t
/// along w ([frame.width_min, frame.width_max]) is only as fine as the vertices whose volume
/// changed, and which columns of vertices at a side change moves from step to step.
/// Where the tool's own extent along w (`tool_lo`, `tool_hi`, s coordinates [m]) lies within
/// `reach` of an end of that extent, the end is moved to the tool's side: the tool goes on in
/// the soil up to there, since a column of vertices at most `reach` apart lies between. The
/// slice range (index_min, index_max) follows.
void snapWidthToTool(SlicingFrame& frame, double tool_lo, double tool_hi, double reach);

/// Build the frame from the tool plane fit (its point and normal; width axis and extent are
/// recomputed here from P_t with slicingWidthAxis so the fallback is ours), the pose (origin and
/// fallback width axis) and gravity. Throws Error for a non-positive slice width or zero gravity.
SlicingFrame makeSlicingFrame(const Vec3& plane_point, const Vec3& plane_normal, const Pose& pose,
                              const Vec3& gravity, double slice_width,
                              const std::vector<RemovedSample>& removed);

/// Tool points P_t of one slice, projected on its tool line.
struct SliceToolPoints {
  int count = 0;            ///< P_t points in the strip
  double tip_t = 0.0;       ///< lowest projection b . (s_t - p_t) [m]
  Vec3 tip_point = Vec3::Zero();  ///< the P_t point with that projection [m]
  double top_t = 0.0;       ///< highest projection [m]
};
/// Per slice (index_min..index_max, in order) the P_t statistics of its strip (a point within
/// 1e-6 w_s of a boundary counts in both strips: a vertex column on a boundary is not split
/// between them by round-off). A strip with
/// no point (w_s below the vertex spacing, or an edge slice narrower than a cell) takes those of
/// the points within `window_half_width - w_s/2` (+ the tie) of its overlap with the tool's width
/// [max(k w_s, width_min), min((k+1) w_s, width_max)], and if there is none, within twice that
/// (a cell), then four times (two cells);
/// for an interior slice the first is within `window_half_width` of its mid-plane (the slope
/// march's window, w_s/2 + dx/2; <= w_s/2 disables the fallback).
std::vector<SliceToolPoints> sliceToolPoints(const SlicingFrame& frame,
                                             const std::vector<RemovedSample>& removed,
                                             double window_half_width = 0.0);

/// Velocity of the tool point `at` (v + omega x r about `origin`), projected onto the slicing
/// plane (w component removed) [m/s].
Vec3 sliceVelocity(const Vec3& v, const Vec3& omega, const Vec3& origin, const Vec3& at,
                   const Vec3& width_axis);

}  // namespace terracut
