#include "levelset/tool_shape.h"

#include "levelset/mesh_validity.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "levelset/carve_detail.h"
#include "levelset/mesh_sdf.h"
#include "levelset/obj_loader.h"

namespace terracut {

namespace {

// Box [lo, hi] in the local frame. isBox() promises the carver that sdf() is exactly the box
// SDF of localBounds(), which lets it scan-convert the box column by column.
class BoxTool final : public ToolShape {
 public:
  BoxTool(const Vec3& lo, const Vec3& hi) : lo_(lo), hi_(hi) {}
  double sdf(const Vec3& p, Vec3* closest) const override {
    return detail::boxSdfClosest(lo_, hi_, p, closest);
  }
  Aabb localBounds() const override {
    Aabb b;
    b.lo = lo_;
    b.hi = hi_;
    return b;
  }
  bool isBox() const override { return true; }
  void triangles(std::vector<Vec3>& vertices, std::vector<int>& indices) const override {
    // Corner c has bit 0 -> x, bit 1 -> y, bit 2 -> z at hi.
    vertices.clear();
    indices.clear();
    for (int c = 0; c < 8; ++c)
      vertices.emplace_back(c & 1 ? hi_.x() : lo_.x(), c & 2 ? hi_.y() : lo_.y(), c & 4 ? hi_.z() : lo_.z());
    // Two triangles per face, counter-clockwise seen from outside.
    static const int kQuads[6][4] = {
        {0, 4, 6, 2},  // -x
        {1, 3, 7, 5},  // +x
        {0, 1, 5, 4},  // -y
        {2, 6, 7, 3},  // +y
        {0, 2, 3, 1},  // -z
        {4, 5, 7, 6},  // +z
    };
    for (const auto& q : kQuads) {
      indices.insert(indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
    }
  }

 private:
  Vec3 lo_, hi_;  ///< local corners [m]
};

// A closed mesh's thinnest wall (ToolShape::thinnest): from every triangle's centroid along
// its inward normal, the distance to the next triangle; at most the box's smallest extent.
// Centroids measure a wall's thickness, not the taper of a sharpened edge towards 0 at the
// edge itself. A ray that leaves through nothing (only for a mesh that is not closed, which
// makeMeshTool then rejects) is ignored.
double meshThinnest(const MeshSdf& sdf) {
  const Aabb b = sdf.bounds();
  double thinnest = (b.hi - b.lo).minCoeff();
  const double t_min = 1e-9 * (b.hi - b.lo).norm();  // past the triangle the ray starts on [m]
  const std::vector<Vec3>& v = sdf.vertices();
  for (const Eigen::Vector3i& t : sdf.triangles()) {
    const Vec3 &a = v[size_t(t[0])], &bb = v[size_t(t[1])], &c = v[size_t(t[2])];
    const Vec3 n = (bb - a).cross(c - a).normalized();  // outward (counter-clockwise seen from outside)
    // Only a wall thinner than the thinnest so far matters: the ray stops there (fewer nodes).
    const double wall = sdf.rayHit((a + bb + c) / 3.0, -n, t_min, thinnest);
    if (std::isfinite(wall)) thinnest = std::min(thinnest, wall);
  }
  return thinnest;
}

// Closed triangle mesh, signed distance by angle-weighted pseudonormals (MeshSdf).
class MeshTool final : public ToolShape {
 public:
  MeshTool(std::vector<Vec3> v, std::vector<Eigen::Vector3i> t)
      : sdf_(std::move(v), std::move(t)), thinnest_(meshThinnest(sdf_)) {}
  double sdf(const Vec3& p, Vec3* closest) const override { return sdf_.signedDistance(p, closest); }
  Aabb localBounds() const override { return sdf_.bounds(); }
  double thinnest() const override { return thinnest_; }
  void triangles(std::vector<Vec3>& vertices, std::vector<int>& indices) const override {
    vertices = sdf_.vertices();
    indices.clear();
    for (const auto& t : sdf_.triangles()) indices.insert(indices.end(), {t[0], t[1], t[2]});
  }
  bool closed() const { return sdf_.isClosed(); }
  MeshTopology topology() const { return analyseMesh(sdf_.vertices(), sdf_.triangles()); }

 private:
  MeshSdf sdf_;
  double thinnest_;  ///< meshThinnest() [m]
};

}  // namespace

std::unique_ptr<ToolShape> makeBoxTool(const Vec3& lo, const Vec3& hi) {
  if (!lo.allFinite() || !hi.allFinite()) throw Error("box tool: corners must be finite");
  if (!(hi.array() > lo.array()).all())
    throw Error("box tool: hi must exceed lo on every axis");
  return std::make_unique<BoxTool>(lo, hi);
}

std::unique_ptr<ToolShape> makePlateTool(double width, double length, double thickness) {
  if (!(width > 0.0) || !(length > 0.0) || !(thickness > 0.0) || !std::isfinite(width) ||
      !std::isfinite(length) || !std::isfinite(thickness))
    throw Error("plate tool: width, length and thickness must be positive, got " + std::to_string(width) +
                ", " + std::to_string(length) + ", " + std::to_string(thickness));
  // docs/model.md section 10: x in [-w/2, w/2], y in [0, length], z in [-thickness, 0] (front face z = 0).
  return std::make_unique<BoxTool>(Vec3(-0.5 * width, 0.0, -thickness), Vec3(0.5 * width, length, 0.0));
}

std::unique_ptr<ToolShape> makeMeshTool(const std::string& obj_path) {
  ObjMesh m = loadObj(obj_path);
  // The carver needs an inside: an open mesh has none, so its sign would be meaningless; an
  // inside-out one carves everything but the tool.
  // Degenerate triangles are dropped by the signed distance; the topology is checked on the
  // triangles it keeps.
  auto tool = std::make_unique<MeshTool>(std::move(m.vertices), std::move(m.triangles));
  checkToolMesh(tool->topology(), obj_path);
  return tool;
}

}  // namespace terracut
