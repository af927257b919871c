#pragma once
/// Conversions between the project's value types (core/types.h: Vec3, Quat, Pose; double
/// precision, world frame of docs/model.md section 1) and Bullet's (btVector3, btQuaternion,
/// btTransform; btScalar, float unless Bullet is built with double precision). One place for
/// them, so that every Bullet user converts alike: a quaternion read back is normalised
/// (btScalar round-off), and a pose handed to Bullet has its rotation normalised first.
/// Used by particles/particle_system.cpp and sim/dynamic_tool.cpp.

#include <btBulletDynamicsCommon.h>

#include "core/types.h"

namespace terracut::bullet {

inline btVector3 bt(const Vec3& v) { return btVector3(btScalar(v.x()), btScalar(v.y()), btScalar(v.z())); }
inline Vec3 eig(const btVector3& v) { return Vec3(v.x(), v.y(), v.z()); }

/// As given: normalise first if `q` may have drifted.
inline btQuaternion bt(const Quat& q) {
  return btQuaternion(btScalar(q.x()), btScalar(q.y()), btScalar(q.z()), btScalar(q.w()));
}
inline Quat eig(const btQuaternion& q) { return Quat(q.w(), q.x(), q.y(), q.z()).normalized(); }

/// Local -> world transform of `pose`, rotation normalised.
inline btTransform bt(const Pose& pose) { return btTransform(bt(pose.rotation.normalized()), bt(pose.position)); }
inline Pose eig(const btTransform& t) { return Pose{eig(t.getOrigin()), eig(t.getRotation())}; }

}  // namespace terracut::bullet
