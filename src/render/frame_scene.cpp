#include "render/frame_scene.h"

#include "core/error.h"
#include "levelset/tool_shape.h"

namespace terracut {

Eigen::Matrix4f poseMatrix(const Pose& pose) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.topLeftCorner<3, 3>() = pose.rotation.normalized().toRotationMatrix().cast<float>();
  m.topRightCorner<3, 1>() = pose.position.cast<float>();
  return m;
}

TriangleMesh toolMesh(const ToolShape& shape) {
  std::vector<Vec3> vertices;
  std::vector<int> indices;
  shape.triangles(vertices, indices);
  if (indices.size() % 3 != 0)
    throw Error("toolMesh: index count " + std::to_string(indices.size()) +
                " is not a multiple of 3");
  TriangleMesh mesh;
  mesh.positions.reserve(vertices.size());
  for (const Vec3& v : vertices) mesh.positions.push_back(v.cast<float>());
  mesh.indices.reserve(indices.size());
  for (int i : indices) {
    if (i < 0 || static_cast<size_t>(i) >= vertices.size())
      throw Error("toolMesh: index " + std::to_string(i) + " outside the " +
                  std::to_string(vertices.size()) + " vertices");
    mesh.indices.push_back(static_cast<uint32_t>(i));
  }
  return mesh;
}

}  // namespace terracut
