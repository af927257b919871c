#include "particles/collision_mesh.h"

#include <cmath>
#include <numbers>
#include <unordered_map>
#include <vector>

namespace terracut {

bool simplifyPlanarChunk(const TriangleMesh& mesh, TriangleMesh& out, double plane_tol) {
  const size_t nt = mesh.triangleCount(), nv = mesh.positions.size();
  if (nt <= 2) return false;  // nothing to gain
  auto P = [&](uint32_t i) { return mesh.positions[i].cast<double>(); };

  // Area vector of the whole mesh and the sum of the triangles' areas: equal (to round-off)
  // only when every triangle faces the same way in one plane.
  Vec3 N = Vec3::Zero();
  double sum_area2 = 0.0;  // sum of |cross| = twice the areas [m^2]
  for (size_t t = 0; t < nt; ++t) {
    const uint32_t a = mesh.indices[3 * t], b = mesh.indices[3 * t + 1], c = mesh.indices[3 * t + 2];
    if (a >= nv || b >= nv || c >= nv) return false;
    const Vec3 x = (P(b) - P(a)).cross(P(c) - P(a));
    N += x;
    sum_area2 += x.norm();
  }
  const double area2 = N.norm();
  if (!(area2 > 0.0) || sum_area2 > area2 * (1.0 + 1e-6)) return false;
  const Vec3 n = N / area2;
  Vec3 centroid = Vec3::Zero();
  for (size_t i = 0; i < nv; ++i) centroid += P(uint32_t(i));
  centroid /= double(nv);
  const double d = n.dot(centroid);
  for (size_t i = 0; i < nv; ++i)
    if (std::abs(n.dot(P(uint32_t(i))) - d) > plane_tol) return false;

  // Boundary: directed edges whose reverse no triangle has. Each boundary vertex must have
  // exactly one outgoing boundary edge (manifold disk), and the loop must use them all.
  std::unordered_map<uint64_t, int> edges;
  edges.reserve(3 * nt);
  auto key = [&](uint32_t a, uint32_t b) { return uint64_t(a) * uint64_t(nv) + b; };
  for (size_t t = 0; t < nt; ++t)
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = mesh.indices[3 * t + e], b = mesh.indices[3 * t + (e + 1) % 3];
      if (++edges[key(a, b)] > 1) return false;  // non-manifold or inconsistent orientation
    }
  std::vector<int64_t> next(nv, -1);
  size_t boundary_edges = 0;
  int64_t start = -1;
  for (size_t t = 0; t < nt; ++t)  // triangle order: deterministic start vertex
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = mesh.indices[3 * t + e], b = mesh.indices[3 * t + (e + 1) % 3];
      if (edges.count(key(b, a))) continue;
      if (next[a] != -1) return false;  // two boundary edges leave a: not a disk
      next[a] = b;
      ++boundary_edges;
      if (start < 0) start = a;
    }
  if (start < 0) return false;  // closed surface
  std::vector<uint32_t> loop;
  for (int64_t v = start;;) {
    loop.push_back(uint32_t(v));
    v = next[v];
    if (v < 0) return false;
    if (v == start) break;
    if (loop.size() > boundary_edges) return false;
  }
  if (loop.size() != boundary_edges) return false;  // several loops: holes or pieces

  // The outline's area must be the mesh's (one disk, not overlapping).
  double outline2 = 0.0;
  for (size_t i = 0; i < loop.size(); ++i)
    outline2 += n.dot(P(loop[i]).cross(P(loop[(i + 1) % loop.size()])));
  if (std::abs(outline2 - area2) > 1e-6 * area2) return false;

  // Drop outline vertices on a straight edge (their neighbours' triangles meet the fan's
  // edge at a T-junction on that same line).
  std::vector<uint32_t> poly = loop;
  for (bool changed = true; changed && poly.size() > 3;) {
    changed = false;
    for (size_t i = 0; i < poly.size() && poly.size() > 3; ++i) {
      const Vec3 p = P(poly[(i + poly.size() - 1) % poly.size()]), c = P(poly[i]),
                 q = P(poly[(i + 1) % poly.size()]);
      const Vec3 e1 = c - p, e2 = q - c;
      if (e1.dot(e2) > 0.0 && e1.cross(e2).norm() <= 1e-6 * e1.norm() * e2.norm()) {
        poly.erase(poly.begin() + long(i));
        changed = true;
        --i;
      }
    }
  }
  // Convex, turning once around: every turn to the left about n, turns summing to 2 pi.
  double turning = 0.0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec3 p = P(poly[(i + poly.size() - 1) % poly.size()]), c = P(poly[i]),
               q = P(poly[(i + 1) % poly.size()]);
    const Vec3 e1 = c - p, e2 = q - c;
    const double s = n.dot(e1.cross(e2));
    if (!(s > 0.0)) return false;
    turning += std::atan2(s, e1.dot(e2));
  }
  if (std::abs(turning - 2.0 * std::numbers::pi) > 1e-6) return false;

  out.clear();
  const Eigen::Vector3f nf = n.cast<float>();
  for (uint32_t v : poly) {
    out.positions.push_back(mesh.positions[v]);
    out.normals.push_back(nf);
  }
  for (uint32_t i = 1; i + 1 < poly.size(); ++i) out.indices.insert(out.indices.end(), {0u, i, i + 1});
  return true;
}

}  // namespace terracut
