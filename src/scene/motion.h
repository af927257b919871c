// Kinematic tool motion scripts (docs/model.md section 10): linear, keyframes (position lerp,
// rotation slerp) and a chain of revolute joints with rate schedules.
#pragma once

#include <memory>

#include "core/types.h"
#include "core/motion_config.h"
#include "core/tool_state.h"

namespace terracut {


class Motion {
 public:
  virtual ~Motion() = default;
  virtual ToolState state(double t) const = 0;
};

/// The motion of a scene's tool; `initial` is the scene's tool pose at t = 0.
std::unique_ptr<Motion> makeMotion(const MotionConfig& config, const Pose& initial);

/// Pose of joint j's frame at time t for a joint chain (for rendering the arm parts).
/// position = joint j's pivot at t; rotation = the rotation of the link joint j drives
/// (joints 0..j composed), so a point x0 fixed to that link at t = 0 is at
/// position + rotation * (x0 - pivot_j(0)). Empty unless config.type is MotionType::Joints.
std::vector<Pose> jointPoses(const MotionConfig& config, double t);

}  // namespace terracut
