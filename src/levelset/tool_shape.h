// Implicit tool geometry f_t in the tool's local frame (docs/model.md section 10): origin at the
// centre of the cutting edge, +x along the width, +y up the tool, +z the front normal.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/types.h"

namespace terracut {

class ToolShape {
 public:
  virtual ~ToolShape() = default;
  /// Signed distance [m] from a local point to the tool surface (negative inside); the
  /// closest surface point (local) is written to *closest when non-null.
  virtual double sdf(const Vec3& p_local, Vec3* closest) const = 0;
  /// Local bounding box of the solid [m].
  virtual Aabb localBounds() const = 0;
  /// The tool's thinnest wall [m]. The carve's sub-steps (substepCount, levelset/carve.cpp)
  /// and the tip walk's search for thin tools (cutting/cutting_model.cpp) are sized by it:
  /// a wall thinner than a sub-step's travel would pass vertices without containing them.
  /// A box: its smallest extent. A mesh: the smallest distance from a triangle's centroid
  /// along its inward normal to the next triangle, at most the box's smallest extent (a
  /// bucket of 1 cm plates has a thick box but 1 cm walls; docs/model.md section 10).
  virtual double thinnest() const {
    const Aabb b = localBounds();
    return (b.hi - b.lo).minCoeff();
  }
  /// Convex solids that are an oriented box can be scan-converted column by column.
  virtual bool isBox() const { return false; }
  /// Triangles (local coordinates) for rendering and Bullet collision.
  virtual void triangles(std::vector<Vec3>& vertices, std::vector<int>& indices) const = 0;
  /// The solid as a union of local boxes, when it is one (a box: itself; a bucket: its four
  /// plates); empty otherwise. The particles collide with a compound of these boxes instead
  /// of the triangles (particles/particle_system.h).
  virtual std::vector<Aabb> boxes() const { return {}; }
  /// The local box that holds carried soil (a bucket's cavity), or false when the tool
  /// carries none. Particles at rest relative to the tool with their centre in it join the
  /// carried volume (docs/model.md section 6).
  virtual bool carryRegion(Aabb* region) const {
    (void)region;
    return false;
  }
};

/// Axis-aligned box in the local frame: [lo, hi] [m]. A plate of docs/model.md section 10 is the box
/// x in [-w/2, w/2], y in [0, length], z in [-thickness, 0].
std::unique_ptr<ToolShape> makeBoxTool(const Vec3& lo, const Vec3& hi);
std::unique_ptr<ToolShape> makePlateTool(double width, double length, double thickness);
/// The open bucket of BucketShape (levelset/tool_shape_config.h, docs/model.md section 10):
/// floor, back wall and two side walls of one thickness. Throws Error unless every size is
/// finite and positive, width > 2 thickness and length > thickness (a cavity exists).
std::unique_ptr<ToolShape> makeBucketTool(double width, double length, double height, double thickness);
/// Closed triangle mesh from an OBJ file (local coordinates), signed distance with
/// angle-weighted pseudonormals (Baerentzen & Aanaes 2002).
std::unique_ptr<ToolShape> makeMeshTool(const std::string& obj_path);

}  // namespace terracut
