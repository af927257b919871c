// Signed distance to a triangle mesh (Baerentzen & Aanaes 2002, "Generating signed distance
// fields from triangle meshes", IMM-TR-2002-21): the unsigned distance is that to the closest
// point on the mesh, found through a bounding volume hierarchy over the triangles; the sign
// is that of (p - c) . n, where c is the closest point and n the angle-weighted pseudonormal
// of the feature c lies on (the face itself, one of its edges, or one of its vertices).
// For a closed, consistently oriented (counter-clockwise seen from outside) manifold mesh the
// sign is correct everywhere, including near edges and vertices, where a face normal alone
// fails. The paper builds f_{s,0} this way ("Modeling Terrain Deformations").
//
// Open meshes (a terrain sheet): the sign is that of the side of the sheet the point lies on,
// which is what a terrain needs wherever the closest point is interior to the sheet. Beyond a
// boundary edge the sign comes from the boundary face's normal, i.e. the sheet is extended by
// its boundary faces' planes; keep the region of interest over the sheet's footprint.
//
// Thread safety: queries are const and allocate nothing shared; concurrent queries are fine.
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.h"

namespace terracut {

class MeshSdf {
 public:
  /// Takes the mesh by value (vertices [m], 0-based triangle indices). Degenerate triangles
  /// (zero area) are dropped: they carry no surface and no normal. Throws terracut::Error for
  /// an index out of range, a non-finite vertex, or a mesh with no non-degenerate triangle.
  MeshSdf(std::vector<Vec3> vertices, std::vector<Eigen::Vector3i> triangles);

  /// Signed distance [m] from p (mesh coordinates) to the surface, negative inside (below
  /// the sheet for terrains); the closest surface point is written to *closest when non-null.
  double signedDistance(const Vec3& p, Vec3* closest = nullptr) const;
  /// Unsigned distance [m]; cheaper (no pseudonormal lookup).
  double distance(const Vec3& p, Vec3* closest = nullptr) const;

  /// The smallest t in (t_min, t_max] at which the ray origin + t dir (dir a unit vector)
  /// meets a triangle (Moller and Trumbore 1997, "Fast, minimum storage ray/triangle
  /// intersection", through the hierarchy), or +infinity when it meets none there [m].
  double rayHit(const Vec3& origin, const Vec3& dir, double t_min, double t_max) const;

  /// Bounding box of the mesh [m].
  Aabb bounds() const { return bounds_; }
  /// True when every edge is shared by exactly two triangles traversed in opposite
  /// directions (closed, consistently oriented, edge-manifold): then the sign is exact.
  bool isClosed() const { return closed_; }

  const std::vector<Vec3>& vertices() const { return vertices_; }
  /// The triangles kept (degenerate ones removed), in input order.
  const std::vector<Eigen::Vector3i>& triangles() const { return triangles_; }
  int droppedDegenerate() const { return dropped_; }

 private:
  // Feature of a triangle on which the closest point lies.
  enum class Feature : uint8_t { Face, EdgeAB, EdgeBC, EdgeCA, VertA, VertB, VertC };
  struct Node {
    Vec3 lo, hi;
    int first;  ///< leaf: first triangle (BVH order); inner: index of the left child
    int count;  ///< leaf: triangle count (> 0); inner: 0 (right child is first + 1)
  };
  struct Hit {
    double d2 = 1e300;
    int tri = -1;  ///< BVH-ordered triangle
    Feature feature = Feature::Face;
    Vec3 point = Vec3::Zero();
  };

  void buildBvh();
  void buildNode(int id, int first, int count, const std::vector<Vec3>& centroids, int depth);
  void computePseudonormals();
  Hit closest(const Vec3& p) const;
  static Feature closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                                   Vec3& out);

  std::vector<Vec3> vertices_;
  std::vector<Eigen::Vector3i> triangles_;
  std::vector<int> order_;  ///< BVH position -> index into triangles_
  std::vector<Node> nodes_;
  // Per BVH-ordered triangle: corner positions (for cache-friendly leaf tests) and the
  // pseudonormals of its face and its three edges (AB, BC, CA); vertex pseudonormals per vertex.
  std::vector<Vec3> tri_a_, tri_b_, tri_c_;
  std::vector<Vec3> face_normal_;
  std::vector<Vec3> edge_normal_;  ///< 3 per BVH-ordered triangle
  std::vector<Vec3> vertex_normal_;
  Aabb bounds_;
  bool closed_ = false;
  int dropped_ = 0;
};

}  // namespace terracut
