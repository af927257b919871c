#include "sim/dynamic_tool.h"

#include <cassert>

#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/ConstraintSolver/btGeneric6DofSpring2Constraint.h>

#include "core/error.h"
#include "particles/bullet_convert.h"

namespace terracut {

using bullet::bt;
using bullet::eig;

struct DynamicTool::Bullet {
  btDefaultCollisionConfiguration collision_config;
  btCollisionDispatcher dispatcher{&collision_config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &collision_config};
  std::unique_ptr<btBoxShape> shape;
  std::unique_ptr<btDefaultMotionState> motion_state;
  std::unique_ptr<btRigidBody> body;
  std::unique_ptr<btGeneric6DofSpring2Constraint> soil;
  btJointFeedback feedback;
  double last_dt = 0.0;
};

DynamicTool::DynamicTool(const MotionConfig& config, const ToolShape& shape, const Pose& initial,
                         const Vec3& gravity)
    : config_(config), bt_(std::make_unique<Bullet>()) {
  assert(config.mass > 0.0);  // guaranteed by the schema (tool.motion.mass)
  const Aabb b = shape.localBounds();
  com_local_ = 0.5 * (b.lo + b.hi);
  const Vec3 ext = b.hi - b.lo;
  bt_->world.setGravity(bt(gravity));
  bt_->shape = std::make_unique<btBoxShape>(bt(0.5 * ext));
  btVector3 inertia;
  bt_->shape->calculateLocalInertia(btScalar(config.mass), inertia);
  btTransform tr(bt(initial.rotation), bt(initial.toWorld(com_local_)));
  bt_->motion_state = std::make_unique<btDefaultMotionState>(tr);
  btRigidBody::btRigidBodyConstructionInfo info(btScalar(config.mass), bt_->motion_state.get(), bt_->shape.get(), inertia);
  info.m_linearDamping = 0;
  info.m_angularDamping = 0;
  bt_->body = std::make_unique<btRigidBody>(info);
  bt_->body->setActivationState(DISABLE_DEACTIVATION);
  // The tool body collides with nothing here: particles see it as a kinematic copy.
  bt_->world.addRigidBody(bt_->body.get(), 0, 0);
  if (config.hold_weight) bt_->body->setGravity(btVector3(0, 0, 0));
  if (config.lock_rotation) bt_->body->setAngularFactor(btVector3(0, 0, 0));

  bt_->soil = std::make_unique<btGeneric6DofSpring2Constraint>(*bt_->body, btTransform::getIdentity());
  for (int i = 0; i < 6; ++i) {
    bt_->soil->setLimit(i, 1, -1);  // lower > upper: the axis is free, only the motor acts
    bt_->soil->enableMotor(i, true);
    bt_->soil->setTargetVelocity(i, 0);
    bt_->soil->setMaxMotorForce(i, 0);
  }
  bt_->soil->setJointFeedback(&bt_->feedback);
  bt_->world.addConstraint(bt_->soil.get(), true);
  state_.pose = initial;
}

DynamicTool::~DynamicTool() {
  bt_->world.removeConstraint(bt_->soil.get());
  bt_->world.removeRigidBody(bt_->body.get());
}

void DynamicTool::setResistance(const Vec3& force, const Vec3& torque_about_origin) {
  resist_force_ = force;
  resist_torque_ = torque_about_origin;
}

void DynamicTool::setExternalLoad(const Vec3& force, const Vec3& torque_about_origin) {
  ext_force_ = force;
  ext_torque_ = torque_about_origin;
}

ToolState DynamicTool::step(double dt) {
  btRigidBody& body = *bt_->body;
  const Quat q = state_.pose.rotation;
  const Vec3 com = state_.pose.toWorld(com_local_);
  const Vec3 arm = state_.pose.position - com;  // origin relative to the centre of mass
  // Re-anchor the constraint at the current pose: no positional error, velocity motors only.
  btTransform anchor(bt(q), bt(com));
  bt_->soil->setFrames(anchor, btTransform::getIdentity());  // A = the fixed world, B = the tool
  const Vec3 torque_com = resist_torque_ + arm.cross(resist_force_);
  for (int i = 0; i < 3; ++i) {
    const Vec3 e = q * Vec3::Unit(i);
    bt_->soil->setMaxMotorForce(i, btScalar(std::abs(resist_force_.dot(e))));
    bt_->soil->setMaxMotorForce(3 + i, btScalar(std::abs(torque_com.dot(e))));
  }
  body.clearForces();
  const Vec3 drive_torque_com = config_.drive_torque + ext_torque_ + arm.cross(ext_force_);
  body.applyCentralForce(bt(config_.drive_force + ext_force_));
  body.applyTorque(bt(drive_torque_com));
  bt_->world.stepSimulation(btScalar(dt), 0, btScalar(dt));
  bt_->last_dt = dt;

  const btTransform& tr = body.getWorldTransform();
  const Quat rot = eig(tr.getRotation());
  const Vec3 c = eig(tr.getOrigin());
  state_.pose.rotation = rot;
  state_.pose.position = c - rot * com_local_;
  state_.angular_velocity = eig(body.getAngularVelocity());
  state_.velocity = eig(body.getLinearVelocity()) + state_.angular_velocity.cross(state_.pose.position - c);
  return state_;
}

Vec3 DynamicTool::constraintForce() const { return eig(bt_->feedback.m_appliedForceBodyB); }

Vec3 DynamicTool::constraintTorque() const {
  // Feedback torque is about the centre of mass; move it to the origin.
  const Vec3 com = state_.pose.toWorld(com_local_);
  const Vec3 f = constraintForce();
  return eig(bt_->feedback.m_appliedTorqueBodyB) + (com - state_.pose.position).cross(f);
}

bool DynamicTool::halted() const {
  return state_.velocity.norm() < 1e-4 && state_.angular_velocity.norm() < 1e-4;
}

}  // namespace terracut
