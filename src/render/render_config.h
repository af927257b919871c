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

/// What keeps the renderer from forming a view out of a camera it holds in single precision
/// (Eigen::Vector3f, relative to the frame's float origin): eye and target the same point, or
/// up zero or within 1e-6 of parallel to the view. The renderer refuses such a camera
/// (Renderer), and the scene check asks the same function so that it names the key.
enum class CameraFault { None, SamePoint, Up };
inline CameraFault cameraFault(const Eigen::Vector3f& eye, const Eigen::Vector3f& target, const Eigen::Vector3f& up) {
  const Eigen::Vector3f view = target - eye;
  if (!(view.norm() > 0.0f)) return CameraFault::SamePoint;
  if (!(up.norm() > 0.0f) || view.normalized().cross(up.normalized()).norm() < 1e-6f) return CameraFault::Up;
  return CameraFault::None;
}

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
