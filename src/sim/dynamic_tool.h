// A dynamic tool held back by the soil failure constraint (docs/model.md section 8; paper,
// Introduction: "We model this soil failure force via a 6-DOF constraint ... The maximum
// force and torque that the constraint can add to the tool, i.e. the force required to fail
// the soil, are computed through ... the FEE").
//
// The tool is a Bullet rigid body driven by a constant force and torque (the machine). The
// soil is one velocity motor along the motion, applied here as a force on the body before
// Bullet integrates it (issue 12, docs/wedge_physics.md): the force that would stop the
// centre of mass in this step, c_h = -m v* / dt (v* = velocity after the step without the
// soil), within the ball |c| <= |F| when c . F >= 0 and 0 otherwise (the tool leaves the soil
// face and nothing holds it, not even sideways): the tool halts when the
// drive's push is within |F|; above, it moves with (drive - |F|) / m along the motion; the
// soil cannot pull a tool that is drawn back out of it. The torque about the centre of mass
// likewise (c_h = -I w* / dt, bound |M_com|). Before issue 12 each tool axis was bounded by
// |F . e_i| in both directions (resisting up to sqrt(3) |F|, also a retreating tool).
//
// The FEE that sets the bounds is evaluated for the motion the tool attempts in the next step
// (attemptedVelocity; issue 12 item 5, docs/wedge_physics.md "A dynamic tool at rest"): a tool
// at rest meets the resistance of the direction its drive pushes it, not Eq. 3 at v = 0.
// The bounds come from the FEE result of the last step in which the tool cut (a halted tool
// carves nothing, but the soil in front of it is still there and still needs the same force
// to fail); they drop to zero when the tool moves without touching soil. A tool that starts in
// the soil has the bounds of its initial placement from the first step (sim/simulation.cpp;
// docs/model.md section 8).
#pragma once

#include <memory>

#include "core/motion_config.h"
#include "core/tool_state.h"
#include "core/types.h"
#include "levelset/tool_shape.h"

class btDiscreteDynamicsWorld;
class btRigidBody;
class btGeneric6DofSpring2Constraint;
struct btJointFeedback;

namespace terracut {

class DynamicTool {
 public:
  DynamicTool(const MotionConfig& config, const ToolShape& shape, const Pose& initial, const Vec3& gravity);
  ~DynamicTool();
  DynamicTool(const DynamicTool&) = delete;
  DynamicTool& operator=(const DynamicTool&) = delete;

  /// Soil failure bounds for the next step: the FEE force [N] on the tool and its moment
  /// about the tool origin [N m], world frame.
  void setResistance(const Vec3& force, const Vec3& torque_about_origin);
  /// Other loads on the tool for the next step (particle contacts) [N], [N m] about the origin.
  void setExternalLoad(const Vec3& force, const Vec3& torque_about_origin);
  /// The soil the tool carries (a bucket's, docs/model.md section 6) [kg]: it moves with the
  /// tool, so the body's mass is tool.motion.mass plus this, and its inertia that of the
  /// solid box of the tool's bounds with that mass (the carried soil spread like the tool,
  /// its centre of mass the box's: an approximation that matters only with rotation free).
  /// Its weight is not added here: it is in the external load (ParticleSystem::toolForce).
  /// A carried particle joins and leaves at rest relative to the tool, so changing the mass
  /// keeps the velocity.
  void setCarriedMass(double mass);
  double mass() const { return config_.mass + carried_mass_; }  ///< the body's mass [kg]
  /// Integrate one step of dt [s]; returns the new state of the tool origin.
  ToolState step(double dt);

  const ToolState& state() const { return state_; }
  /// The motion the tool attempts in a step of dt [s] from its current state: the velocity
  /// it would reach without the soil, under the drive, the external load of the last
  /// setExternalLoad and gravity (unless hold_weight), v* = v + dt (drive / m + g); of the
  /// tool origin [m/s] (v*_com + w* x (origin - com)) and angular [rad/s] (w* = w + dt I^-1 tau,
  /// 0 with lock_rotation). step() bounds the soil's motor with these (the halting load is
  /// -m v*_com / dt); the cutting model evaluates the FEE along them (issue 12 item 5,
  /// docs/wedge_physics.md "A dynamic tool at rest").
  Vec3 attemptedVelocity(double dt) const;
  Vec3 attemptedAngularVelocity(double dt) const;
  /// Force [N] and torque about the origin [N m] that the constraint applied in the last step.
  Vec3 constraintForce() const;
  Vec3 constraintTorque() const;
  /// Speed of the origin below 1e-4 m/s and angular speed below 1e-4 rad/s.
  bool halted() const;

 private:
  MotionConfig config_;
  Vec3 com_local_;                 ///< centre of mass in the tool frame [m]
  double carried_mass_ = 0.0;      ///< setCarriedMass() [kg]
  ToolState state_;
  Vec3 resist_force_ = Vec3::Zero(), resist_torque_ = Vec3::Zero();
  Vec3 ext_force_ = Vec3::Zero(), ext_torque_ = Vec3::Zero();
  Vec3 applied_force_ = Vec3::Zero();   ///< soil force on the centre of mass, last step [N]
  Vec3 applied_torque_ = Vec3::Zero();  ///< soil torque about the centre of mass, last step [N m]
  struct Bullet;
  std::unique_ptr<Bullet> bt_;
  Vec3 freeComVelocity(double dt) const;      ///< v*_com [m/s]
  Vec3 freeAngularVelocity(double dt) const;  ///< w* [rad/s]
  Vec3 driveTorqueCom() const;                ///< drive + external torque about the centre of mass [N m]
  Mat3 invInertiaWorld() const;               ///< [1/(kg m^2)]
};

}  // namespace terracut
