#include "levelset/mesh_validity.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <string>
#include <unordered_map>

#include "core/error.h"

namespace terracut {

namespace {

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

}  // namespace

MeshTopology analyseMesh(const std::vector<Vec3>& v, const std::vector<Eigen::Vector3i>& tris) {
  MeshTopology t;
  t.triangles = long(tris.size());
  // Undirected edge (lo, hi) -> count of uses along lo->hi and hi->lo.
  std::unordered_map<std::uint64_t, std::pair<int, int>> edges;
  edges.reserve(tris.size() * 2);
  for (const Eigen::Vector3i& f : tris) {
    const Vec3 &a = v[size_t(f[0])], &b = v[size_t(f[1])], &c = v[size_t(f[2])];
    t.signed_volume += a.dot(b.cross(c)) / 6.0;
    t.up_area += 0.5 * (b - a).cross(c - a).z();
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t p = std::uint32_t(f[k]), q = std::uint32_t(f[(k + 1) % 3]);
      const bool fwd = p < q;
      const std::uint64_t key = fwd ? (std::uint64_t(p) << 32 | q) : (std::uint64_t(q) << 32 | p);
      auto& e = edges[key];
      (fwd ? e.first : e.second)++;
    }
  }
  for (const Vec3& p : v) t.bounds.extend(p);
  for (const auto& [key, e] : edges) {
    const int uses = e.first + e.second;
    if (uses == 1) ++t.boundary_edges;
    if (uses > 2) ++t.nonmanifold_edges;
    if (uses == 2 && e.first != 1) ++t.misoriented_edges;
  }
  return t;
}

void checkToolMesh(const MeshTopology& t, const std::string& name) {
  if (!t.closed()) {
    throw Error("mesh tool " + name + ": the mesh must be closed and consistently oriented (" +
                std::to_string(t.boundary_edges) + " boundary, " + std::to_string(t.nonmanifold_edges) +
                " non-manifold, " + std::to_string(t.misoriented_edges) + " inconsistently oriented edges)");
  }
  if (!(t.signed_volume > 0.0)) {
    throw Error("mesh tool " + name + ": the mesh is inside out (signed volume " + num(t.signed_volume) +
                " m^3 <= 0): its faces must be counter-clockwise seen from outside");
  }
}

void checkTerrainMesh(const MeshTopology& t, const std::string& name, const Aabb* grid) {
  if (t.nonmanifold_edges > 0 || t.misoriented_edges > 0) {
    throw Error("mesh terrain " + name + ": not consistently oriented (" + std::to_string(t.nonmanifold_edges) +
                " edges shared by more than two faces, " + std::to_string(t.misoriented_edges) +
                " traversed twice in the same direction)");
  }
  if (t.closed()) {
    if (!(t.signed_volume > 0.0)) {
      throw Error("mesh terrain " + name + ": the closed mesh is inside out (signed volume " + num(t.signed_volume) +
                  " m^3 <= 0)");
    }
    return;
  }
  // An open sheet: soil lies below it, so it must face up; its net projected area is its
  // footprint (walls add nothing, an overhang's fold cancels).
  if (!(t.up_area > 0.0)) {
    throw Error("mesh terrain " + name + ": an open mesh (" + std::to_string(t.boundary_edges) +
                " boundary edges) must be a sheet facing up (soil below it), but its net upward "
                "projected area is " + num(t.up_area) + " m^2; a solid must be closed");
  }
  if (!grid) return;
  const double gx = grid->hi.x() - grid->lo.x(), gy = grid->hi.y() - grid->lo.y();
  const double tol = 1e-6 * std::max(gx, gy);
  const bool covers = t.bounds.lo.x() <= grid->lo.x() + tol && t.bounds.lo.y() <= grid->lo.y() + tol &&
                      t.bounds.hi.x() >= grid->hi.x() - tol && t.bounds.hi.y() >= grid->hi.y() - tol;
  if (!covers || t.up_area < gx * gy * (1.0 - 1e-6)) {
    throw Error("mesh terrain " + name + ": an open sheet must cover the grid's horizontal extent [" +
                num(grid->lo.x()) + ", " + num(grid->hi.x()) + "] x [" + num(grid->lo.y()) + ", " +
                num(grid->hi.y()) + "] m; it spans [" + num(t.bounds.lo.x()) + ", " + num(t.bounds.hi.x()) +
                "] x [" + num(t.bounds.lo.y()) + ", " + num(t.bounds.hi.y()) + "] m with net projected area " +
                num(t.up_area) + " m^2 (grid: " + num(gx * gy) + " m^2)");
  }
}

}  // namespace terracut
