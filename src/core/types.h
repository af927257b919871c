// Basic geometric types shared by every layer of terracut.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace terracut {

using Vec3 = Eigen::Vector3d;  ///< world or local coordinates [m]
using Vec2 = Eigen::Vector2d;
using Vec3i = Eigen::Vector3i;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

/// Rigid pose of a tool or body: world = rotation * local + position.
struct Pose {
  Vec3 position = Vec3::Zero();         ///< origin of the local frame in world [m]
  Quat rotation = Quat::Identity();      ///< local -> world rotation

  Vec3 toWorld(const Vec3& local) const { return rotation * local + position; }
  Vec3 toLocal(const Vec3& world) const { return rotation.conjugate() * (world - position); }
  Vec3 dirToWorld(const Vec3& d) const { return rotation * d; }
  Vec3 dirToLocal(const Vec3& d) const { return rotation.conjugate() * d; }
};

/// Axis-aligned box [m].
struct Aabb {
  Vec3 lo = Vec3::Constant(1e300);
  Vec3 hi = Vec3::Constant(-1e300);
  void extend(const Vec3& p) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
  void grow(double r) { lo.array() -= r; hi.array() += r; }
  bool empty() const { return (lo.array() > hi.array()).any(); }
  /// Corner c = 0..7 of the box: bit 0 of c picks hi.x, bit 1 hi.y, bit 2 hi.z.
  Vec3 corner(int c) const { return Vec3(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z()); }
};

/// Sums of outer products u v^T over a point set, element by element: m(a, b) += u_a v_b,
/// the same products and sums as `m += u * v.transpose()` (bit for bit). Written as that
/// matrix expression in a loop, g++ 12 at -O2 kept the product on the stack and read it back
/// across its own stores, a store-forwarding stall per point that took about 70 % of the tool
/// plane fits' time (docs/performance.md "Store-forwarding stalls").
struct OuterSum {
  double m[3][3] = {};
  void add(const Vec3& u, const Vec3& v) {
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) m[a][b] += u[a] * v[b];
    }
  }
  Mat3 matrix() const {
    Mat3 r;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) r(a, b) = m[a][b];
    }
    return r;
  }
};

/// Tool frame from the scene's pose convention (docs/model.md section 10): local +x is the width
/// axis, +z the front normal (cutting face), +y = +z x +x runs from the edge up the tool.
/// `normal` and `width_axis` need not be exactly orthogonal: the width axis is
/// re-orthogonalised against the normal.
Quat toolFrame(const Vec3& normal, const Vec3& width_axis);

}  // namespace terracut
