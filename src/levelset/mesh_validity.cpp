#include "levelset/mesh_validity.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <memory>
#include <numbers>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/error.h"
#include "levelset/mesh_sdf.h"

namespace terracut {

namespace {

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

/// Union-find over vertex indices.
struct Parts {
  std::vector<int> parent;
  explicit Parts(size_t n) : parent(n) {
    for (size_t i = 0; i < n; ++i) parent[i] = int(i);
  }
  int find(int x) {
    while (parent[size_t(x)] != x) x = parent[size_t(x)] = parent[size_t(parent[size_t(x)])];
    return x;
  }
  void join(int a, int b) { parent[size_t(find(a))] = find(b); }
};

/// The mesh's parts (triangles connected through shared vertices), numbered by first
/// appearance: per triangle, per vertex (-1 for a vertex no triangle uses), and their count.
struct MeshParts {
  std::vector<int> of_triangle, of_vertex;
  size_t count = 0;
};

MeshParts meshParts(size_t vertices, const std::vector<Eigen::Vector3i>& tris) {
  Parts parts(vertices);
  for (const Eigen::Vector3i& f : tris) {
    parts.join(f[0], f[1]);
    parts.join(f[1], f[2]);
  }
  std::unordered_map<int, int> index;  // root vertex -> part number
  MeshParts m;
  m.of_triangle.resize(tris.size());
  m.of_vertex.assign(vertices, -1);
  for (size_t n = 0; n < tris.size(); ++n) {
    const int p = index.emplace(parts.find(tris[n][0]), int(index.size())).first->second;
    m.of_triangle[n] = p;
    for (int k = 0; k < 3; ++k) m.of_vertex[size_t(tris[n][k])] = p;
  }
  m.count = index.size();
  return m;
}

/// Winding number of the triangles `tris` (those with part[] == `part`) about x: the sum of
/// their solid angles over 4 pi (Van Oosterom & Strackee 1983), 1 inside an outward closed
/// surface, 0 outside.
double windingNumber(const std::vector<Vec3>& v, const std::vector<Eigen::Vector3i>& tris,
                     const std::vector<int>& part, int which, const Vec3& x) {
  double omega = 0.0;
  for (size_t n = 0; n < tris.size(); ++n) {
    if (part[n] != which) continue;
    const Vec3 a = v[size_t(tris[n][0])] - x, b = v[size_t(tris[n][1])] - x, c = v[size_t(tris[n][2])] - x;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    omega += 2.0 * std::atan2(num, den);
  }
  return omega / (4.0 * std::numbers::pi);
}

/// The parts check shared by tools and terrains (MeshTopology::inverted_components).
void refuseInvertedParts(const MeshTopology& t, const std::string& what) {
  if (t.inverted_components == 0) return;
  throw Error(what + ": " + std::to_string(t.inverted_components) + " of its " + std::to_string(t.components) +
              " parts are inside out (closed, signed volume <= 0, and not a cavity inside another part)");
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
  // Parts: per connected part its signed volume and whether it is closed.
  const MeshParts mp = meshParts(v.size(), tris);
  const std::vector<int>& part = mp.of_triangle;
  t.components = long(mp.count);
  std::vector<double> volume(mp.count, 0.0);
  std::vector<char> open(mp.count, 0);
  for (size_t n = 0; n < tris.size(); ++n) {
    const Vec3 &a = v[size_t(tris[n][0])], &b = v[size_t(tris[n][1])], &c = v[size_t(tris[n][2])];
    volume[size_t(part[n])] += a.dot(b.cross(c)) / 6.0;
  }
  for (const auto& [key, e] : edges) {
    const int uses = e.first + e.second;
    if (uses == 1) ++t.boundary_edges;
    if (uses > 2) ++t.nonmanifold_edges;
    if (uses == 2 && e.first != 1) ++t.misoriented_edges;
    if (uses != 2 || e.first != 1) open[size_t(mp.of_vertex[size_t(key >> 32)])] = 1;
  }
  // A closed part of volume <= 0 is allowed only as a cavity: one of its vertices inside an
  // outward closed part (winding number about 1; a vertex on that part's surface, as of a
  // coincident copy, gives at most 1/2 and does not count).
  if (t.components > 1 || (t.components == 1 && !open[0] && !(volume[0] > 0.0))) {
    std::vector<char> seen(mp.count, 0);
    for (size_t n = 0; n < tris.size(); ++n) {
      const int p = part[n];
      if (open[size_t(p)] || volume[size_t(p)] > 0.0 || seen[size_t(p)]) continue;
      seen[size_t(p)] = 1;  // one vertex per part is tested
      const Vec3& x = v[size_t(tris[n][0])];
      bool enclosed = false;
      for (size_t q = 0; q < mp.count && !enclosed; ++q) {
        if (int(q) == p || open[q] || !(volume[q] > 0.0)) continue;
        enclosed = windingNumber(v, tris, part, int(q), x) > 0.75;
      }
      if (!enclosed) ++t.inverted_components;
    }
  }
  return t;
}

std::string overlappingParts(const std::vector<Vec3>& v, const std::vector<Eigen::Vector3i>& tris) {
  // Per part (meshParts): its triangles, re-indexed.
  const MeshParts mp = meshParts(v.size(), tris);
  std::vector<std::vector<Eigen::Vector3i>> part_tris(mp.count);
  std::vector<std::vector<Vec3>> part_vertices(mp.count);
  std::vector<std::unordered_map<int, int>> local(mp.count);
  for (size_t n = 0; n < tris.size(); ++n) {
    const Eigen::Vector3i& f = tris[n];
    const int p = mp.of_triangle[n];
    Eigen::Vector3i g;
    for (int k = 0; k < 3; ++k) {
      auto [it, fresh] = local[size_t(p)].emplace(f[k], int(part_vertices[size_t(p)].size()));
      if (fresh) part_vertices[size_t(p)].push_back(v[size_t(f[k])]);
      g[k] = it->second;
    }
    part_tris[size_t(p)].push_back(g);
  }
  if (part_tris.size() < 2) return "";
  // The outward closed parts, each with its signed distance (exact in sign: closed).
  std::vector<std::unique_ptr<MeshSdf>> sdf(part_tris.size());
  for (size_t p = 0; p < part_tris.size(); ++p) {
    double volume = 0.0;
    for (const Eigen::Vector3i& f : part_tris[p]) {
      const Vec3 &a = part_vertices[p][size_t(f[0])], &b = part_vertices[p][size_t(f[1])], &c = part_vertices[p][size_t(f[2])];
      volume += a.dot(b.cross(c)) / 6.0;
    }
    if (!(volume > 0.0)) continue;
    try {
      auto m = std::make_unique<MeshSdf>(part_vertices[p], part_tris[p]);
      if (m->isClosed()) sdf[p] = std::move(m);
    } catch (const Error&) {
      // No triangle with an area: not a part that can hold anything.
    }
  }
  for (size_t q = 0; q < sdf.size(); ++q) {
    if (!sdf[q]) continue;
    const Aabb bq = sdf[q]->bounds();
    // Strictly inside: beyond round-off of the part's size.
    const double tol = 1e-9 * (bq.hi - bq.lo).norm();
    for (size_t p = 0; p < sdf.size(); ++p) {
      if (p == q || !sdf[p]) continue;
      const Aabb bp = sdf[p]->bounds();
      if ((bp.lo.array() > bq.hi.array()).any() || (bq.lo.array() > bp.hi.array()).any()) continue;
      const std::string pair = "parts " + std::to_string(q + 1) + " and " + std::to_string(p + 1);
      const std::vector<Vec3>& pv = part_vertices[p];
      auto inside = [&](const Vec3& x) { return sdf[q]->signedDistance(x) < -tol; };
      for (const Vec3& x : pv) {
        if (inside(x)) return pair + " overlap (a vertex of part " + std::to_string(p + 1) + " lies inside part " +
                              std::to_string(q + 1) + ")";
      }
      for (const Eigen::Vector3i& f : part_tris[p]) {
        const Vec3 &a = pv[size_t(f[0])], &b = pv[size_t(f[1])], &c = pv[size_t(f[2])];
        // A face inside the other part whose corners all lie on its surface (two boxes that
        // share their extents along two axes); its edges' midpoints likewise.
        if (inside((a + b + c) / 3.0) || inside(0.5 * (a + b)) || inside(0.5 * (b + c)) || inside(0.5 * (c + a)))
          return pair + " overlap (a face of part " + std::to_string(p + 1) + " lies inside part " +
                 std::to_string(q + 1) + ")";
        // An edge through the other part's surface (parts crossing without a vertex inside).
        for (int k = 0; k < 3; ++k) {
          const Vec3& e0 = pv[size_t(f[k])];
          const Vec3 d = pv[size_t(f[(k + 1) % 3])] - e0;
          const double len = d.norm();
          if (!(len > 2.0 * tol)) continue;
          if (std::isfinite(sdf[q]->rayHit(e0, d / len, tol, len - tol)))
            return pair + " overlap (an edge of part " + std::to_string(p + 1) + " crosses the surface of part " +
                   std::to_string(q + 1) + ")";
        }
      }
    }
  }
  return "";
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
  refuseInvertedParts(t, "mesh tool " + name);
}

void checkTerrainMesh(const MeshTopology& t, const std::string& name, const Aabb* grid) {
  if (t.nonmanifold_edges > 0 || t.misoriented_edges > 0) {
    throw Error("mesh terrain " + name + ": not consistently oriented (" + std::to_string(t.nonmanifold_edges) +
                " edges shared by more than two faces, " + std::to_string(t.misoriented_edges) +
                " traversed twice in the same direction)");
  }
  if (t.closed() && !(t.signed_volume > 0.0)) {
    throw Error("mesh terrain " + name + ": the closed mesh is inside out (signed volume " + num(t.signed_volume) +
                " m^3 <= 0)");
  }
  refuseInvertedParts(t, "mesh terrain " + name);
  if (t.closed()) return;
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
                num(t.up_area) + " m^2 (grid: " + num(gx * gy) +
                " m^2; the grid reaches its last vertex, at grid.max or up to a cell of grid.dx beyond it)");
  }
}

}  // namespace terracut
