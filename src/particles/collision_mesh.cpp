#include "particles/collision_mesh.h"

#include <cmath>
#include <numbers>
#include <unordered_map>
#include <vector>

namespace terracut {

namespace {

Vec3 pos(const TriangleMesh& mesh, uint32_t i) { return mesh.positions[i].cast<double>(); }

// The unit normal n of a mesh whose triangles all face the same way in one plane (within
// plane_tol [m]), and twice its area area2 [m^2]; false for any other mesh. The area vector
// of the whole mesh and the sum of the triangles' areas are equal (to round-off) only then.
bool planeOf(const TriangleMesh& mesh, double plane_tol, Vec3& n, double& area2) {
  const size_t nt = mesh.triangleCount(), nv = mesh.positions.size();
  Vec3 N = Vec3::Zero();
  double sum_area2 = 0.0;  // sum of |cross| = twice the areas [m^2]
  for (size_t t = 0; t < nt; ++t) {
    const uint32_t a = mesh.indices[3 * t], b = mesh.indices[3 * t + 1], c = mesh.indices[3 * t + 2];
    if (a >= nv || b >= nv || c >= nv) return false;
    const Vec3 x = (pos(mesh, b) - pos(mesh, a)).cross(pos(mesh, c) - pos(mesh, a));
    N += x;
    sum_area2 += x.norm();
  }
  area2 = N.norm();
  if (!(area2 > 0.0) || sum_area2 > area2 * (1.0 + 1e-6)) return false;
  n = N / area2;
  Vec3 centroid = Vec3::Zero();
  for (size_t i = 0; i < nv; ++i) centroid += pos(mesh, uint32_t(i));
  centroid /= double(nv);
  const double d = n.dot(centroid);
  for (size_t i = 0; i < nv; ++i)
    if (std::abs(n.dot(pos(mesh, uint32_t(i))) - d) > plane_tol) return false;
  return true;
}

// The boundary loop of a mesh that is one manifold disk: directed edges whose reverse no
// triangle has; each boundary vertex must have exactly one outgoing boundary edge, and the
// loop must use them all. False otherwise (closed, holes, pieces, inconsistent orientation).
bool boundaryLoop(const TriangleMesh& mesh, std::vector<uint32_t>& loop) {
  const size_t nt = mesh.triangleCount(), nv = mesh.positions.size();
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
  loop.clear();
  for (int64_t v = start;;) {
    loop.push_back(uint32_t(v));
    v = next[v];
    if (v < 0) return false;
    if (v == start) break;
    if (loop.size() > boundary_edges) return false;
  }
  return loop.size() == boundary_edges;  // else several loops: holes or pieces
}

// Drop outline vertices on a straight edge (their neighbours' triangles meet the fan's edge
// at a T-junction on that same line).
std::vector<uint32_t> dropStraightVertices(const TriangleMesh& mesh, std::vector<uint32_t> poly) {
  for (bool changed = true; changed && poly.size() > 3;) {
    changed = false;
    for (size_t i = 0; i < poly.size() && poly.size() > 3; ++i) {
      const Vec3 p = pos(mesh, poly[(i + poly.size() - 1) % poly.size()]), c = pos(mesh, poly[i]),
                 q = pos(mesh, poly[(i + 1) % poly.size()]);
      const Vec3 e1 = c - p, e2 = q - c;
      if (e1.dot(e2) > 0.0 && e1.cross(e2).norm() <= 1e-6 * e1.norm() * e2.norm()) {
        poly.erase(poly.begin() + long(i));
        changed = true;
        --i;
      }
    }
  }
  return poly;
}

// Convex, turning once around: every turn to the left about n, turns summing to 2 pi.
bool convexOnce(const TriangleMesh& mesh, const std::vector<uint32_t>& poly, const Vec3& n) {
  double turning = 0.0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec3 p = pos(mesh, poly[(i + poly.size() - 1) % poly.size()]), c = pos(mesh, poly[i]),
               q = pos(mesh, poly[(i + 1) % poly.size()]);
    const Vec3 e1 = c - p, e2 = q - c;
    const double s = n.dot(e1.cross(e2));
    if (!(s > 0.0)) return false;
    turning += std::atan2(s, e1.dot(e2));
  }
  return std::abs(turning - 2.0 * std::numbers::pi) <= 1e-6;
}

}  // namespace

bool simplifyPlanarChunk(const TriangleMesh& mesh, TriangleMesh& out, double plane_tol) {
  if (mesh.triangleCount() <= 2) return false;  // nothing to gain
  Vec3 n;
  double area2 = 0.0;
  if (!planeOf(mesh, plane_tol, n, area2)) return false;
  std::vector<uint32_t> loop;
  if (!boundaryLoop(mesh, loop)) return false;

  // The outline's area must be the mesh's (one disk, not overlapping).
  double outline2 = 0.0;
  for (size_t i = 0; i < loop.size(); ++i)
    outline2 += n.dot(pos(mesh, loop[i]).cross(pos(mesh, loop[(i + 1) % loop.size()])));
  if (std::abs(outline2 - area2) > 1e-6 * area2) return false;

  const std::vector<uint32_t> poly = dropStraightVertices(mesh, loop);
  if (!convexOnce(mesh, poly, n)) return false;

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
