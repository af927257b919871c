#include "sim/dynamic_tool.h"

#include <cassert>
#include <cmath>
#include <string>

#include <btBulletDynamicsCommon.h>

#include "core/error.h"
#include "particles/bullet_convert.h"

namespace terracut {

using bullet::bt;
using bullet::eig;
namespace {
/// The soil's velocity motor along the motion (docs/wedge_physics.md): the Euclidean
/// halting load `halt` [N or N m] within the ball |c| <= bound when it pushes the tool back
/// from the soil (c . e >= 0, e = the resisting direction, the FEE force's): the soil holds
/// the tool with up to |F| in any direction that pushes into it. A halting load with
/// c . e < 0 means the attempted motion leaves the soil face: the tool separates from the
/// soil, which then neither pulls nor holds it sideways (0).
Vec3 boundedMotor(const Vec3& halt, const Vec3& resist) {
  const double bound = resist.norm();
  if (!(bound > 0.0)) return Vec3::Zero();
  const Vec3 e = resist / bound;
  if (halt.dot(e) < 0.0) return Vec3::Zero();
  const double n = halt.norm();
  return n <= bound ? halt : Vec3(halt * (bound / n));
}
}  // namespace

struct DynamicTool::Bullet {
  btDefaultCollisionConfiguration collision_config;
  btCollisionDispatcher dispatcher{&collision_config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &collision_config};
  std::unique_ptr<btBoxShape> shape;
  std::unique_ptr<btDefaultMotionState> motion_state;
  std::unique_ptr<btRigidBody> body;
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
  state_.pose = initial;
}

DynamicTool::~DynamicTool() { bt_->world.removeRigidBody(bt_->body.get()); }

void DynamicTool::setCarriedMass(double mass) {
  if (!(mass >= 0.0) || !std::isfinite(mass))
    throw Error("DynamicTool::setCarriedMass: the carried mass must be finite and >= 0, got " + std::to_string(mass));
  if (mass == carried_mass_) return;
  carried_mass_ = mass;
  const btScalar total = btScalar(config_.mass + carried_mass_);
  btVector3 inertia;
  bt_->shape->calculateLocalInertia(total, inertia);
  // Bullet scales the body's gravity force by the new mass from its own gravity acceleration,
  // which hold_weight set to zero: the weight stays held (the test checks it).
  bt_->body->setMassProps(total, inertia);
  bt_->body->updateInertiaTensor();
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
  const Vec3 com = state_.pose.toWorld(com_local_);
  const Vec3 arm = state_.pose.position - com;  // origin relative to the centre of mass
  const Vec3 torque_com = resist_torque_ + arm.cross(resist_force_);
  body.clearForces();
  const Vec3 drive_force = config_.drive_force + ext_force_;
  const Vec3 drive_torque_com = driveTorqueCom();
  const double m = mass();
  const Vec3 v_free = freeComVelocity(dt);
  applied_force_ = boundedMotor(-m * v_free / dt, resist_force_);
  applied_torque_ = Vec3::Zero();
  if (!config_.lock_rotation) {
    const Mat3 inv_inertia = invInertiaWorld();
    const Vec3 w_free = freeAngularVelocity(dt);
    applied_torque_ = boundedMotor(-(inv_inertia.inverse() * w_free) / dt, torque_com);
  }
  body.applyCentralForce(bt(drive_force + applied_force_));
  body.applyTorque(bt(drive_torque_com + applied_torque_));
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

Vec3 DynamicTool::driveTorqueCom() const {
  const Vec3 arm = state_.pose.position - state_.pose.toWorld(com_local_);  // origin relative to the centre of mass
  return config_.drive_torque + ext_torque_ + arm.cross(ext_force_);
}

Mat3 DynamicTool::invInertiaWorld() const {
  const btMatrix3x3& bi = bt_->body->getInvInertiaTensorWorld();
  Mat3 inv_inertia;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) inv_inertia(r, c) = bi[r][c];
  return inv_inertia;
}

// Bullet's step is semi-implicit Euler: v' = v + dt (f / m + g), w' = w + dt I^-1 tau.
Vec3 DynamicTool::freeComVelocity(double dt) const {
  const btRigidBody& body = *bt_->body;
  const Vec3 drive_force = config_.drive_force + ext_force_;
  return eig(body.getLinearVelocity()) + dt * (drive_force / mass() + eig(body.getGravity()));
}

Vec3 DynamicTool::freeAngularVelocity(double dt) const {
  if (config_.lock_rotation) return Vec3::Zero();
  return eig(bt_->body->getAngularVelocity()) + dt * (invInertiaWorld() * driveTorqueCom());
}

Vec3 DynamicTool::attemptedVelocity(double dt) const {
  const Vec3 com = state_.pose.toWorld(com_local_);
  return freeComVelocity(dt) + freeAngularVelocity(dt).cross(state_.pose.position - com);
}

Vec3 DynamicTool::attemptedAngularVelocity(double dt) const { return freeAngularVelocity(dt); }

Vec3 DynamicTool::constraintForce() const { return applied_force_; }

Vec3 DynamicTool::constraintTorque() const {
  // Feedback torque is about the centre of mass; move it to the origin.
  const Vec3 com = state_.pose.toWorld(com_local_);
  const Vec3 f = constraintForce();
  return applied_torque_ + (com - state_.pose.position).cross(f);
}

bool DynamicTool::halted() const {
  return state_.velocity.norm() < 1e-4 && state_.angular_velocity.norm() < 1e-4;
}

}  // namespace terracut
