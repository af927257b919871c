// Indexed triangle mesh shared by the mesher, the renderer and the particle terrain.
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.h"

namespace terracut {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> positions;  ///< world [m]
  std::vector<Eigen::Vector3f> normals;    ///< unit, pointing out of the soil (into the air)
  std::vector<uint32_t> indices;           ///< 3 per triangle, counter-clockwise seen from outside

  size_t triangleCount() const { return indices.size() / 3; }
  void clear() { positions.clear(); normals.clear(); indices.clear(); }
};

}  // namespace terracut
