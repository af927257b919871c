// Internals shared by tool_shape.cpp and carve.cpp: the exact signed distance of an
// axis-aligned box, inlined so that the carving loop avoids a virtual call per vertex.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/types.h"

namespace terracut::detail {

/// Exact signed distance [m] from p to the box [lo, hi] (negative inside). Inside, the
/// distance is that to the nearest face, so it agrees with boxSdfClosest().
inline double boxSdf(const Vec3& lo, const Vec3& hi, const Vec3& p) {
  const double qx = std::max(lo.x() - p.x(), p.x() - hi.x());
  const double qy = std::max(lo.y() - p.y(), p.y() - hi.y());
  const double qz = std::max(lo.z() - p.z(), p.z() - hi.z());
  const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0), oz = std::max(qz, 0.0);
  const double outside = std::sqrt(ox * ox + oy * oy + oz * oz);
  const double inside = std::min(std::max(qx, std::max(qy, qz)), 0.0);
  return outside + inside;
}

/// Same distance, with the closest point of the box surface. Outside it is the clamp of p
/// to the box; inside it is p projected onto the nearest face (ties: lowest axis, lo face
/// before hi face, so the result is deterministic).
inline double boxSdfClosest(const Vec3& lo, const Vec3& hi, const Vec3& p, Vec3* closest) {
  const Vec3 c = p.cwiseMax(lo).cwiseMin(hi);
  if (c != p) {
    if (closest) *closest = c;
    return (p - c).norm();
  }
  double best = 1e300;
  int axis = 0;
  bool upper = false;
  for (int a = 0; a < 3; ++a) {
    const double dlo = p[a] - lo[a];
    const double dhi = hi[a] - p[a];
    if (dlo < best) { best = dlo; axis = a; upper = false; }
    if (dhi < best) { best = dhi; axis = a; upper = true; }
  }
  if (closest) {
    *closest = p;
    (*closest)[axis] = upper ? hi[axis] : lo[axis];
  }
  return -best;
}

}  // namespace terracut::detail
