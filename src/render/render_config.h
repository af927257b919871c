// Configuration of the rendered frames (keys render.*, docs/scene_keys.md). Plain values,
// no OpenGL.
#pragma once

#include "core/types.h"

namespace terracut {

struct CameraConfig {
  Vec3 eye = Vec3(-6, -8, 5);          ///< [m]
  Vec3 target = Vec3(2, 0, 0);         ///< [m]
  Vec3 up = Vec3(0, 0, 1);
  double fov_deg = 45.0;               ///< vertical field of view [deg]
};

struct RenderConfig {
  bool enabled = false;
  int width = 1280;                    ///< [px]
  int height = 720;                    ///< [px]
  int every = 5;                       ///< render one frame every N steps
  CameraConfig camera;
  bool slope_lines = true;
  bool ground_grid = true;
};

}  // namespace terracut
