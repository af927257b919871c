#include "levelset/mesh_sdf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace terracut {

namespace {

constexpr int kLeafSize = 4;  // triangles per BVH leaf: small leaves keep far queries cheap

inline double boxDistance2(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  double d2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double e = p[a] < lo[a] ? lo[a] - p[a] : (p[a] > hi[a] ? p[a] - hi[a] : 0.0);
    d2 += e * e;
  }
  return d2;
}

// Interior angle of triangle (a, b, c) at a [rad].
inline double cornerAngle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = b - a, v = c - a;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

}  // namespace

MeshSdf::MeshSdf(std::vector<Vec3> vertices, std::vector<Eigen::Vector3i> triangles)
    : vertices_(std::move(vertices)) {
  const int nv = int(vertices_.size());
  for (int i = 0; i < nv; ++i) {
    if (!vertices_[i].allFinite()) throw Error("mesh: vertex " + std::to_string(i) + " is not finite");
  }
  triangles_.reserve(triangles.size());
  for (size_t t = 0; t < triangles.size(); ++t) {
    const Eigen::Vector3i& tri = triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || tri[k] >= nv)
        throw Error("mesh: triangle " + std::to_string(t) + " has vertex index " +
                    std::to_string(tri[k]) + " out of range [0, " + std::to_string(nv) + ")");
    }
    const Vec3& a = vertices_[tri[0]];
    const Vec3 n = (vertices_[tri[1]] - a).cross(vertices_[tri[2]] - a);
    // Zero area (repeated index or collinear corners): no surface, no normal.
    if (!(n.squaredNorm() > 0.0)) {
      ++dropped_;
      continue;
    }
    triangles_.push_back(tri);
  }
  if (triangles_.empty()) throw Error("mesh: no triangle with non-zero area");
  for (const auto& tri : triangles_)
    for (int k = 0; k < 3; ++k) bounds_.extend(vertices_[tri[k]]);
  buildBvh();
  computePseudonormals();
}

void MeshSdf::buildBvh() {
  const int n = int(triangles_.size());
  order_.resize(n);
  std::vector<Vec3> centroids(n);
  for (int t = 0; t < n; ++t) {
    order_[t] = t;
    const auto& tri = triangles_[t];
    centroids[t] = (vertices_[tri[0]] + vertices_[tri[1]] + vertices_[tri[2]]) / 3.0;
  }
  nodes_.assign(1, Node{});
  nodes_.reserve(4 * size_t(n) / kLeafSize + 2);
  buildNode(0, 0, n, centroids, 0);
  tri_a_.resize(n);
  tri_b_.resize(n);
  tri_c_.resize(n);
  for (int i = 0; i < n; ++i) {
    const auto& tri = triangles_[order_[i]];
    tri_a_[i] = vertices_[tri[0]];
    tri_b_[i] = vertices_[tri[1]];
    tri_c_[i] = vertices_[tri[2]];
  }
}

// Median split on the longest axis of the centroid bounds. The two children of a node are
// stored adjacently (left at `first`, right at `first + 1`), so a node needs one index.
void MeshSdf::buildNode(int id, int first, int count, const std::vector<Vec3>& centroids, int depth) {
  Aabb box, cbox;
  for (int i = first; i < first + count; ++i) {
    const auto& tri = triangles_[order_[i]];
    for (int k = 0; k < 3; ++k) box.extend(vertices_[tri[k]]);
    cbox.extend(centroids[order_[i]]);
  }
  nodes_[id].lo = box.lo;
  nodes_[id].hi = box.hi;
  // depth cap: only reached with pathological input (median split halves the count)
  if (count <= kLeafSize || depth >= 48) {
    nodes_[id].first = first;
    nodes_[id].count = count;
    return;
  }
  int axis = 0;
  const Vec3 ext = cbox.hi - cbox.lo;
  if (ext.y() > ext[axis]) axis = 1;
  if (ext.z() > ext[axis]) axis = 2;
  const int mid = first + count / 2;
  std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                   [&](int a, int b) {
                     const double ca = centroids[a][axis], cb = centroids[b][axis];
                     return ca < cb || (ca == cb && a < b);  // total order: deterministic
                   });
  const int children = int(nodes_.size());
  nodes_.resize(children + 2);
  nodes_[id].first = children;
  nodes_[id].count = 0;
  buildNode(children, first, mid - first, centroids, depth + 1);
  buildNode(children + 1, mid, first + count - mid, centroids, depth + 1);
}

// Angle-weighted pseudonormals (Baerentzen & Aanaes 2002, section 3): a vertex's normal is
// the sum of its incident face normals weighted by the incident angles; an edge's is the sum
// of its (two) face normals. Edges are matched by sorting (key, triangle), so the summation
// order, and hence every bit of the result, is independent of hashing.
void MeshSdf::computePseudonormals() {
  const int n = int(triangles_.size());
  std::vector<Vec3> unit_normal(n);
  for (int t = 0; t < n; ++t) {
    const auto& tri = triangles_[t];
    const Vec3& a = vertices_[tri[0]];
    unit_normal[t] = (vertices_[tri[1]] - a).cross(vertices_[tri[2]] - a).normalized();
  }
  vertex_normal_.assign(vertices_.size(), Vec3::Zero());
  for (int t = 0; t < n; ++t) {
    const auto& tri = triangles_[t];
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = vertices_[tri[k]];
      const Vec3& q = vertices_[tri[(k + 1) % 3]];
      const Vec3& r = vertices_[tri[(k + 2) % 3]];
      vertex_normal_[tri[k]] += cornerAngle(p, q, r) * unit_normal[t];
    }
  }
  // Edge records: undirected key, triangle, local edge (0 = AB, 1 = BC, 2 = CA), direction.
  struct EdgeRec {
    uint64_t key;
    int tri;
    int local;
    bool forward;  ///< stored as (lower, higher) index order
  };
  std::vector<EdgeRec> recs;
  recs.reserve(3 * size_t(n));
  for (int t = 0; t < n; ++t) {
    const auto& tri = triangles_[t];
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = uint32_t(tri[k]), j = uint32_t(tri[(k + 1) % 3]);
      const uint64_t key = (uint64_t(std::min(i, j)) << 32) | std::max(i, j);
      recs.push_back({key, t, k, i < j});
    }
  }
  std::sort(recs.begin(), recs.end(), [](const EdgeRec& a, const EdgeRec& b) {
    return a.key < b.key || (a.key == b.key && (a.tri < b.tri || (a.tri == b.tri && a.local < b.local)));
  });
  std::vector<Vec3> edge_normal_by_tri(3 * size_t(n), Vec3::Zero());
  closed_ = true;
  for (size_t s = 0; s < recs.size();) {
    size_t e = s;
    Vec3 sum = Vec3::Zero();
    int fwd = 0, bwd = 0;
    while (e < recs.size() && recs[e].key == recs[s].key) {
      sum += unit_normal[recs[e].tri];
      (recs[e].forward ? fwd : bwd)++;
      ++e;
    }
    if (fwd != 1 || bwd != 1) closed_ = false;
    for (size_t r = s; r < e; ++r) edge_normal_by_tri[3 * size_t(recs[r].tri) + recs[r].local] = sum;
    s = e;
  }
  face_normal_.resize(n);
  edge_normal_.resize(3 * size_t(n));
  for (int i = 0; i < n; ++i) {
    const int t = order_[i];
    face_normal_[i] = unit_normal[t];
    for (int k = 0; k < 3; ++k) edge_normal_[3 * size_t(i) + k] = edge_normal_by_tri[3 * size_t(t) + k];
  }
}

// Closest point on triangle (a, b, c) to p, with the Voronoi feature it lies on (Ericson,
// Real-Time Collision Detection, 5.1.5). The feature selects the pseudonormal for the sign.
MeshSdf::Feature MeshSdf::closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b,
                                            const Vec3& c, Vec3& out) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) { out = a; return Feature::VertA; }
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) { out = b; return Feature::VertB; }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    out = a + (d1 / (d1 - d3)) * ab;
    return Feature::EdgeAB;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) { out = c; return Feature::VertC; }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    out = a + (d2 / (d2 - d6)) * ac;
    return Feature::EdgeCA;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    out = b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
    return Feature::EdgeBC;
  }
  const double denom = 1.0 / (va + vb + vc);
  out = a + ab * (vb * denom) + ac * (vc * denom);
  return Feature::Face;
}

// Branch-and-bound descent: nearer child first, subtrees pruned by their box distance.
MeshSdf::Hit MeshSdf::closest(const Vec3& p) const {
  Hit best;
  std::array<std::pair<int, double>, 128> stack;
  int top = 0;
  stack[top++] = {0, boxDistance2(p, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    const auto [id, nd2] = stack[--top];
    if (nd2 >= best.d2) continue;
    const Node& node = nodes_[id];
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        Vec3 q;
        const Feature f = closestOnTriangle(p, tri_a_[i], tri_b_[i], tri_c_[i], q);
        const double d2 = (p - q).squaredNorm();
        if (d2 < best.d2) {
          best.d2 = d2;
          best.tri = i;
          best.feature = f;
          best.point = q;
        }
      }
      continue;
    }
    const int l = node.first, r = node.first + 1;
    const double dl = boxDistance2(p, nodes_[l].lo, nodes_[l].hi);
    const double dr = boxDistance2(p, nodes_[r].lo, nodes_[r].hi);
    // Push the farther first so the nearer is popped first. Depth <= 49 keeps top < 128.
    if (dl <= dr) {
      if (dr < best.d2) stack[top++] = {r, dr};
      if (dl < best.d2) stack[top++] = {l, dl};
    } else {
      if (dl < best.d2) stack[top++] = {l, dl};
      if (dr < best.d2) stack[top++] = {r, dr};
    }
  }
  return best;
}

double MeshSdf::rayHit(const Vec3& origin, const Vec3& dir, double t_min, double t_max) const {
  // Slab test of the ray against a node's box: the entry parameter, or +inf when the ray
  // misses it within (t_min, best].
  Vec3 inv;
  for (int a = 0; a < 3; ++a) inv[a] = 1.0 / dir[a];  // +-inf along an axis the ray is parallel to
  auto enter = [&](const Node& n, double best) {
    double t0 = t_min, t1 = best;
    for (int a = 0; a < 3; ++a) {
      double lo = (n.lo[a] - origin[a]) * inv[a], hi = (n.hi[a] - origin[a]) * inv[a];
      if (std::isnan(lo) || std::isnan(hi)) {  // parallel and on the slab's plane: inside it
        lo = -std::numeric_limits<double>::infinity();
        hi = std::numeric_limits<double>::infinity();
      }
      if (lo > hi) std::swap(lo, hi);
      t0 = std::max(t0, lo);
      t1 = std::min(t1, hi);
    }
    return t0 <= t1 ? t0 : std::numeric_limits<double>::infinity();
  };
  // Barycentric slack: a ray through an edge shared by two triangles hits one of them.
  constexpr double kEdge = 1e-12;
  double best = t_max;
  bool hit = false;
  std::array<int, 128> stack;
  int top = 0;
  if (std::isfinite(enter(nodes_[0], best))) stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (!(enter(node, best) <= best)) continue;
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const Vec3 e1 = tri_b_[i] - tri_a_[i], e2 = tri_c_[i] - tri_a_[i];
        const Vec3 pv = dir.cross(e2);
        const double det = e1.dot(pv);
        if (det == 0.0) continue;  // the ray is parallel to the triangle
        const double inv_det = 1.0 / det;
        const Vec3 tv = origin - tri_a_[i];
        const double u = tv.dot(pv) * inv_det;
        if (u < -kEdge || u > 1.0 + kEdge) continue;
        const Vec3 qv = tv.cross(e1);
        const double v = dir.dot(qv) * inv_det;
        if (v < -kEdge || u + v > 1.0 + kEdge) continue;
        const double t = e2.dot(qv) * inv_det;
        if (t > t_min && t <= best) {
          best = t;
          hit = true;
        }
      }
      continue;
    }
    // The nearer child is popped first, so that `best` shrinks early.
    const int l = node.first, r = node.first + 1;
    const double tl = enter(nodes_[l], best), tr = enter(nodes_[r], best);
    if (tl <= tr) {
      if (std::isfinite(tr)) stack[top++] = r;  // depth <= 49 keeps top < 128
      if (std::isfinite(tl)) stack[top++] = l;
    } else {
      if (std::isfinite(tl)) stack[top++] = l;
      if (std::isfinite(tr)) stack[top++] = r;
    }
  }
  return hit ? best : std::numeric_limits<double>::infinity();
}

double MeshSdf::distance(const Vec3& p, Vec3* closest_point) const {
  const Hit h = closest(p);
  if (closest_point) *closest_point = h.point;
  return std::sqrt(h.d2);
}

double MeshSdf::signedDistance(const Vec3& p, Vec3* closest_point) const {
  const Hit h = closest(p);
  if (closest_point) *closest_point = h.point;
  const Eigen::Vector3i& tri = triangles_[order_[h.tri]];
  Vec3 n = face_normal_[h.tri];
  switch (h.feature) {
    case Feature::Face: break;
    case Feature::EdgeAB: n = edge_normal_[3 * size_t(h.tri) + 0]; break;
    case Feature::EdgeBC: n = edge_normal_[3 * size_t(h.tri) + 1]; break;
    case Feature::EdgeCA: n = edge_normal_[3 * size_t(h.tri) + 2]; break;
    case Feature::VertA: n = vertex_normal_[tri[0]]; break;
    case Feature::VertB: n = vertex_normal_[tri[1]]; break;
    case Feature::VertC: n = vertex_normal_[tri[2]]; break;
  }
  const double d = std::sqrt(h.d2);
  return (p - h.point).dot(n) < 0.0 ? -d : d;
}

}  // namespace terracut
