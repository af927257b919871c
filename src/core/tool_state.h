// The tool's kinematic state at one instant, shared by the motion scripts, the dynamic tool,
// the particles and the cutting model.
#pragma once

#include "core/types.h"

namespace terracut {

struct ToolState {
  Pose pose;
  Vec3 velocity = Vec3::Zero();          ///< of the tool origin [m/s]
  Vec3 angular_velocity = Vec3::Zero();  ///< [rad/s]
};

}  // namespace terracut
