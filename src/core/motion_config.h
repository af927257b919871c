// Configuration of the tool's initial pose and its motion (kinematic scripts or the dynamic
// body): plain values, used by scene/motion (scripts) and sim/dynamic_tool (dynamic), filled
// from the scene file by scene/ (keys tool.pose.*, tool.motion.*, docs/scene_keys.md).
#pragma once

#include <vector>

#include "core/types.h"

namespace terracut {

struct PoseConfig {
  Vec3 position = Vec3(0, 0, -0.5);    ///< tool origin (centre of the cutting edge) [m]
  Vec3 normal = Vec3(0.866, 0, 0.5);   ///< front normal (+z local)
  Vec3 width_axis = Vec3(0, 1, 0);     ///< width axis (+x local)
  /// As a rigid pose (toolFrame).
  Pose pose() const {
    Pose p;
    p.position = position;
    p.rotation = toolFrame(normal, width_axis);
    return p;
  }
};

struct Keyframe {
  double t = 0.0;                      ///< [s]
  Pose pose;
};

struct JointConfig {
  Vec3 pivot = Vec3::Zero();           ///< world position of the joint axis at t = 0 [m]
  Vec3 axis = Vec3(0, 1, 0);           ///< unit axis (world at t = 0)
  /// Piecewise-constant rate schedule: rate[i] [rad/s] applies from t[i] until t[i+1].
  std::vector<double> schedule_t;      ///< [s]
  std::vector<double> schedule_rate;   ///< [rad/s]
};

enum class MotionType {
  Linear,     ///< constant velocity and angular velocity
  Keyframes,  ///< poses at times (lerp / slerp)
  Joints,     ///< chain of revolute joints with rate schedules
  Dynamic,    ///< rigid body against the soil failure constraint (sim/dynamic_tool.h)
};

struct MotionConfig {
  MotionType type = MotionType::Linear;
  // linear
  Vec3 velocity = Vec3(1, 0, 0);       ///< [m/s]
  Vec3 angular_velocity = Vec3::Zero();///< [rad/s]
  // keyframes
  std::vector<Keyframe> keyframes;
  // joints
  std::vector<JointConfig> joints;     ///< base first; the tool is fixed to the last
  // dynamic (docs/model.md section 8)
  double mass = 2000.0;                ///< [kg]
  Vec3 drive_force = Vec3(1e5, 0, 0);  ///< constant drive on the centre of mass, world [N]
  Vec3 drive_torque = Vec3::Zero();    ///< constant drive torque, world [N m]
  bool hold_weight = true;             ///< the machine carries the tool's weight
  bool lock_rotation = true;           ///< the machine holds the tool's orientation
};

}  // namespace terracut
