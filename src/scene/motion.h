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
  /// The pose at t and its velocity just after t (a schedule that changes at t gives the new
  /// rate; held outside a keyframe range: at rest).
  virtual ToolState state(double t) const = 0;
  /// The same pose, with the velocity with which the script arrives at t (just before t): at
  /// a keyframe or a rate change at t, that of the segment ending there.
  virtual ToolState stateBefore(double t) const { return state(t); }
  /// Whether the script's velocity jumps at some time strictly inside (t0, t1): a keyframe
  /// or a joint's rate change.
  virtual bool changesWithin(double /*t0*/, double /*t1*/) const { return false; }
  /// The tool's state for the step from t0 to t1 (docs/model.md section 2, step 1): the pose
  /// at t1 with the velocity of the motion that ends the step, stateBefore(t1); where the
  /// velocity jumps inside the step, the step's mean velocity instead, the chord
  /// (x(t1) - x(t0)) / (t1 - t0) and the rotation vector of R(t1) R(t0)^-1 over t1 - t0, so
  /// that a step that carved while the script stopped inside it still has the velocity of
  /// that motion. Either way the velocity is that of the sweep the step carved.
  ToolState stepState(double t0, double t1) const;
};

/// The motion of a scene's tool; `initial` is the scene's tool pose at t = 0.
std::unique_ptr<Motion> makeMotion(const MotionConfig& config, const Pose& initial);

/// Pose of joint j's frame at time t for a joint chain (for rendering the arm parts).
/// position = joint j's pivot at t; rotation = the rotation of the link joint j drives
/// (joints 0..j composed), so a point x0 fixed to that link at t = 0 is at
/// position + rotation * (x0 - pivot_j(0)). Empty unless config.type is MotionType::Joints.
std::vector<Pose> jointPoses(const MotionConfig& config, double t);

}  // namespace terracut
