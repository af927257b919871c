// Small 2D polygon helpers for closed-form cross-sections (the plate's swept section of
// docs/model.md section 10): used by the study's analytic removed volume (src/batch/study.cpp)
// and by the carving tests. Polygons are vertex lists, counter-clockwise where it matters.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/types.h"

namespace terracut {

using Polygon2 = std::vector<Vec2>;  ///< vertices in order [m]

/// Cross-section of a plate in the plane of its normal n = (n_x, n_z): edge point o, up axis
/// (-n_z, n_x), `len` along up, `thick` behind the front face [m].
inline Polygon2 plateSection(const Vec2& o, const Vec2& n, double len, double thick) {
  const Vec2 up(-n.y(), n.x());
  return {o - thick * n, o - thick * n + len * up, o + len * up, o};
}

/// Part of a polygon below y = h (Sutherland-Hodgman against one half-plane).
inline Polygon2 clipBelow(const Polygon2& p, double h) {
  Polygon2 out;
  for (size_t a = 0; a < p.size(); ++a) {
    const Vec2& u = p[a];
    const Vec2& v = p[(a + 1) % p.size()];
    const bool iu = u.y() <= h, iv = v.y() <= h;
    if (iu) out.push_back(u);
    if (iu != iv) out.push_back(u + (v - u) * ((h - u.y()) / (v.y() - u.y())));
  }
  return out;
}

/// Unsigned area (shoelace formula) [m^2].
inline double polygonArea(const Polygon2& p) {
  double a = 0.0;
  for (size_t i = 0; i < p.size(); ++i) {
    const Vec2& u = p[i];
    const Vec2& v = p[(i + 1) % p.size()];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * std::abs(a);
}

/// Perimeter [m].
inline double polygonPerimeter(const Polygon2& p) {
  double l = 0.0;
  for (size_t i = 0; i < p.size(); ++i) l += (p[(i + 1) % p.size()] - p[i]).norm();
  return l;
}

/// Convex hull (Andrew's monotone chain), counter-clockwise; fewer than 3 points are returned
/// as they are.
inline Polygon2 convexHull(Polygon2 pts) {
  if (pts.size() < 3) return pts;
  std::sort(pts.begin(), pts.end(),
            [](const Vec2& a, const Vec2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  const auto cross = [](const Vec2& o, const Vec2& a, const Vec2& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  Polygon2 h(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  h.resize(k - 1);
  return h;
}

}  // namespace terracut
