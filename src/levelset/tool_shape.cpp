#include "levelset/tool_shape.h"

#include "levelset/mesh_validity.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "core/error.h"
#include "levelset/carve_detail.h"
#include "levelset/mesh_sdf.h"
#include "levelset/obj_loader.h"

namespace terracut {

namespace {

// The 12 triangles of the box [lo, hi], counter-clockwise seen from outside, appended.
void appendBoxTriangles(const Vec3& lo, const Vec3& hi, std::vector<Vec3>& vertices, std::vector<int>& indices) {
  const int base = int(vertices.size());
  // Corner c has bit 0 -> x, bit 1 -> y, bit 2 -> z at hi.
  for (int c = 0; c < 8; ++c)
    vertices.emplace_back(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z());
  static const int kQuads[6][4] = {
      {0, 4, 6, 2},  // -x
      {1, 3, 7, 5},  // +x
      {0, 1, 5, 4},  // -y
      {2, 6, 7, 3},  // +y
      {0, 2, 3, 1},  // -z
      {4, 5, 7, 6},  // +z
  };
  for (const auto& q : kQuads) {
    indices.insert(indices.end(), {base + q[0], base + q[1], base + q[2], base + q[0], base + q[2], base + q[3]});
  }
}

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
    vertices.clear();
    indices.clear();
    appendBoxTriangles(lo_, hi_, vertices, indices);
  }
  std::vector<Aabb> boxes() const override { return {localBounds()}; }

 private:
  Vec3 lo_, hi_;  ///< local corners [m]
};

// The open bucket (BucketShape): four boxes that overlap where the plates meet, so that a
// point inside a joint is inside both plates. Its signed distance is the union's, the least
// of the four box distances: exact outside (the distance to a union is the least distance to
// its parts) and, inside, the depth below the nearest face of a plate that holds the point
// (at most the true depth; within a joint the deeper plate's, and away from the joints the
// nearest face is the bucket's own surface, so exact there).
class BucketTool final : public ToolShape {
 public:
  BucketTool(double w, double l, double h, double t) : t_(t) {
    const double x = 0.5 * w;
    parts_[0] = {Vec3(-x, 0.0, -t), Vec3(x, l, 0.0)};      // floor (its inner face z = 0 cuts)
    parts_[1] = {Vec3(-x, l - t, -t), Vec3(x, l, h)};      // back wall
    parts_[2] = {Vec3(-x, 0.0, -t), Vec3(-x + t, l, h)};   // side wall at -x
    parts_[3] = {Vec3(x - t, 0.0, -t), Vec3(x, l, h)};     // side wall at +x
    bounds_.lo = Vec3(-x, 0.0, -t);
    bounds_.hi = Vec3(x, l, h);
    cavity_.lo = Vec3(-x + t, 0.0, 0.0);
    cavity_.hi = Vec3(x - t, l - t, h);
  }
  double sdf(const Vec3& p, Vec3* closest) const override {
    double best = 1e300;
    for (const Aabb& b : parts_) {
      Vec3 c;
      const double d = detail::boxSdfClosest(b.lo, b.hi, p, closest ? &c : nullptr);
      if (d < best) {
        best = d;
        if (closest) *closest = c;
      }
    }
    return best;
  }
  Aabb localBounds() const override { return bounds_; }
  double thinnest() const override { return t_; }
  void triangles(std::vector<Vec3>& vertices, std::vector<int>& indices) const override {
    vertices.clear();
    indices.clear();
    for (const Aabb& b : parts_) appendBoxTriangles(b.lo, b.hi, vertices, indices);
  }
  std::vector<Aabb> boxes() const override { return {parts_.begin(), parts_.end()}; }
  bool carryRegion(Aabb* region) const override {
    if (region) *region = cavity_;
    return true;
  }

 private:
  std::array<Aabb, 4> parts_;
  Aabb bounds_, cavity_;
  double t_;  ///< plate thickness [m]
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
  std::string overlaps() const { return overlappingParts(sdf_.vertices(), sdf_.triangles()); }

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

std::unique_ptr<ToolShape> makeBucketTool(double width, double length, double height, double thickness) {
  const bool finite = std::isfinite(width) && std::isfinite(length) && std::isfinite(height) && std::isfinite(thickness);
  if (!finite || !(width > 0.0) || !(length > 0.0) || !(height > 0.0) || !(thickness > 0.0))
    throw Error("bucket tool: width, length, height and thickness must be finite and positive, got " +
                std::to_string(width) + ", " + std::to_string(length) + ", " + std::to_string(height) + ", " +
                std::to_string(thickness));
  if (!(width > 2.0 * thickness) || !(length > thickness))
    throw Error("bucket tool: no cavity: width (" + std::to_string(width) + ") must exceed twice the thickness and length (" +
                std::to_string(length) + ") the thickness (" + std::to_string(thickness) + ")");
  return std::make_unique<BucketTool>(width, length, height, thickness);
}

std::unique_ptr<ToolShape> makeMeshTool(const std::string& obj_path) {
  ObjMesh m = loadObj(obj_path);
  // The carver needs an inside: an open mesh has none, so its sign would be meaningless; an
  // inside-out one carves everything but the tool.
  // Degenerate triangles are dropped by the signed distance; the topology is checked on the
  // triangles it keeps.
  auto tool = std::make_unique<MeshTool>(std::move(m.vertices), std::move(m.triangles));
  checkToolMesh(tool->topology(), obj_path);
  if (const std::string bad = tool->overlaps(); !bad.empty()) {
    throw Error("mesh tool " + obj_path + ": its " + bad +
                ": the signed distance then takes its sign from the faces inside the union and leaves soil inside "
                "the tool; join the parts into one closed surface (a boolean union)");
  }
  return tool;
}

}  // namespace terracut
