// Configuration of the initial soil surface (keys terrain.*, docs/scene_keys.md).
#pragma once

#include <string>

#include "core/types.h"

namespace terracut {

enum class TerrainType {
  Plane,      ///< soil below z = height
  Dome,       ///< the plane plus a spherical cap
  Heightmap,  ///< soil below a grey-level image
  Mesh,       ///< soil inside a closed OBJ mesh
};

struct TerrainConfig {
  TerrainType type = TerrainType::Plane;
  double height = 0.0;                 ///< plane, dome: ground plane height [m]
  Vec2 center = Vec2::Zero();          ///< dome: centre (x, y) [m]
  double radius = 2.0;                 ///< dome: base radius [m]
  double dome_height = 1.0;            ///< dome: cap height [m]
  std::string path;                    ///< heightmap image / OBJ, absolute after loading
  Vec2 size = Vec2(10, 10);            ///< heightmap: extent [m]
  Vec2 height_range = Vec2(0, 1);      ///< heightmap: grey 0 -> z0, 1 -> z1 [m]
};

}  // namespace terracut
