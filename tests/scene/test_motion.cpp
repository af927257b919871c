// Tool motion scripts (docs/model.md section 10) against closed-form poses; velocities against the
// central finite difference of the pose.
#include <doctest/doctest.h>

#include <cmath>

#include "scene/motion.h"

using namespace terracut;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Quat rotY(double a) { return Quat(Eigen::AngleAxisd(a, Vec3::UnitY())); }

double rotationDistance(const Quat& a, const Quat& b) { return a.angularDistance(b); }

// Central differences of the pose at t: velocity of the origin and world angular velocity.
void finiteDifference(const Motion& m, double t, Vec3* v, Vec3* w) {
  const double h = 1e-5;
  const ToolState a = m.state(t - h), b = m.state(t + h);
  *v = (b.pose.position - a.pose.position) / (2 * h);
  const Eigen::AngleAxisd d(b.pose.rotation * a.pose.rotation.conjugate());
  *w = d.axis() * d.angle() / (2 * h);
}

void checkVelocityIsDerivative(const Motion& m, const std::vector<double>& times) {
  for (double t : times) {
    CAPTURE(t);
    Vec3 v, w;
    finiteDifference(m, t, &v, &w);
    const ToolState s = m.state(t);
    CHECK((s.velocity - v).norm() < 1e-6);
    CHECK((s.angular_velocity - w).norm() < 1e-6);
  }
}

JointConfig joint(const Vec3& pivot, const Vec3& axis, std::vector<double> t, std::vector<double> rate_deg_s) {
  JointConfig j;
  j.pivot = pivot;
  j.axis = axis.normalized();
  j.schedule_t = std::move(t);
  for (double r : rate_deg_s) j.schedule_rate.push_back(r * kDeg);
  return j;
}

Pose poseAt(const Vec3& p, const Quat& q) {
  Pose pose;
  pose.position = p;
  pose.rotation = q;
  return pose;
}

}  // namespace

TEST_CASE("linear motion: pose and velocity exact") {
  MotionConfig c;
  c.type = MotionType::Linear;
  c.velocity = Vec3(1.5, -0.25, 0.125);
  c.angular_velocity = Vec3(0, 0.2, 0);
  const Pose p0 = poseAt(Vec3(0, 0, -0.5), toolFrame(Vec3(0.866, 0, 0.5), Vec3(0, 1, 0)));
  const auto m = makeMotion(c, p0);
  for (double t : {0.0, 0.37, 2.0, 4.0}) {
    CAPTURE(t);
    const ToolState s = m->state(t);
    CHECK((s.pose.position - (p0.position + c.velocity * t)).norm() < 1e-15);
    CHECK(rotationDistance(s.pose.rotation, rotY(0.2 * t) * p0.rotation) < 1e-14);
    CHECK(s.velocity == c.velocity);
    CHECK(s.angular_velocity == c.angular_velocity);
  }
  checkVelocityIsDerivative(*m, {0.3, 1.7});
}

TEST_CASE("keyframes: position lerp, rotation slerp, hold outside, analytic velocity") {
  MotionConfig c;
  c.type = MotionType::Keyframes;
  const Quat q0 = Quat::Identity();
  const Quat q1 = Quat(Eigen::AngleAxisd(1.2, Vec3(1, 2, 3).normalized()));
  const Quat q2 = q1 * rotY(-0.7);
  c.keyframes = {{1.0, poseAt(Vec3(0, 0, 0), q0)}, {3.0, poseAt(Vec3(2, 4, -2), q1)},
                 {3.5, poseAt(Vec3(2, 5, -2), q2)}};
  const auto m = makeMotion(c, Pose{});
  // Hold before the first and after the last keyframe, at rest.
  for (double t : {-1.0, 0.0, 1.0}) {
    const ToolState s = m->state(t);
    CHECK(s.pose.position == Vec3::Zero());
    CHECK(rotationDistance(s.pose.rotation, q0) < 1e-15);
    CHECK(s.velocity == Vec3::Zero());
    CHECK(s.angular_velocity == Vec3::Zero());
  }
  for (double t : {3.5, 10.0}) {
    const ToolState s = m->state(t);
    CHECK(s.pose.position == Vec3(2, 5, -2));
    CHECK(rotationDistance(s.pose.rotation, q2) < 1e-15);
    CHECK(s.velocity == Vec3::Zero());
  }
  // Inside the first segment: u = 0.25.
  const ToolState s = m->state(1.5);
  CHECK((s.pose.position - Vec3(0.5, 1, -0.5)).norm() < 1e-15);
  CHECK(rotationDistance(s.pose.rotation, q0.slerp(0.25, q1)) < 1e-14);
  CHECK((s.velocity - Vec3(1, 2, -1)).norm() < 1e-15);
  CHECK((s.angular_velocity - Vec3(1, 2, 3).normalized() * 0.6).norm() < 1e-14);
  // Exactly at a middle keyframe: its pose.
  const ToolState k = m->state(3.0);
  CHECK((k.pose.position - Vec3(2, 4, -2)).norm() < 1e-15);
  CHECK(rotationDistance(k.pose.rotation, q1) < 1e-14);
  // Second segment: slerp at u = 0.6 and the constant angular velocity -0.7 / 0.5 about
  // q1's y axis.
  const ToolState s2 = m->state(3.3);
  CHECK(rotationDistance(s2.pose.rotation, q1.slerp(0.6, q2)) < 1e-14);
  CHECK((s2.angular_velocity - q1 * Vec3(0, -1.4, 0)).norm() < 1e-13);
  checkVelocityIsDerivative(*m, {1.2, 2.9, 3.25});
}

TEST_CASE("keyframes: slerp takes the short way when the quaternions have opposite signs") {
  MotionConfig c;
  c.type = MotionType::Keyframes;
  const Quat qb = Quat(Eigen::AngleAxisd(0.5, Vec3::UnitZ()));
  Quat qneg = qb;
  qneg.coeffs() = -qneg.coeffs();  // the same rotation
  c.keyframes = {{0.0, poseAt(Vec3::Zero(), Quat::Identity())}, {1.0, poseAt(Vec3::Zero(), qneg)}};
  const auto m = makeMotion(c, Pose{});
  CHECK((m->state(0.5).angular_velocity - Vec3(0, 0, 0.5)).norm() < 1e-14);
  CHECK(rotationDistance(m->state(0.5).pose.rotation, Quat(Eigen::AngleAxisd(0.25, Vec3::UnitZ()))) < 1e-14);
}

TEST_CASE("joints: one joint moves a point on a circle") {
  MotionConfig c;
  c.type = MotionType::Joints;
  c.joints = {joint(Vec3(0, 0, 1), Vec3(0, 1, 0), {0.0}, {20.0})};
  const Pose p0 = poseAt(Vec3(2, 0, 1), Quat::Identity());  // radius 2 from the pivot
  const auto m = makeMotion(c, p0);
  for (double t : {0.0, 0.5, 1.0, 4.5, 9.0}) {
    CAPTURE(t);
    const double a = 20.0 * kDeg * t;
    const ToolState s = m->state(t);
    // A positive rate about +y turns +x towards -z (right-hand rule).
    CHECK((s.pose.position - Vec3(2 * std::cos(a), 0, 1 - 2 * std::sin(a))).norm() < 1e-14);
    CHECK(rotationDistance(s.pose.rotation, rotY(a)) < 1e-14);
    CHECK((s.angular_velocity - Vec3(0, 20.0 * kDeg, 0)).norm() < 1e-15);
    const Vec3 v = 2 * 20.0 * kDeg * Vec3(-std::sin(a), 0, -std::cos(a));
    CHECK((s.velocity - v).norm() < 1e-14);
  }
}

TEST_CASE("joints: two planar links (boom and bucket) in closed form") {
  const double L = 3.0, M = 1.25;
  MotionConfig c;
  c.type = MotionType::Joints;
  c.joints = {joint(Vec3(0, 0, 0), Vec3(0, 1, 0), {0.0, 3.5}, {-6.0, 0.0}),
              joint(Vec3(L, 0, 0), Vec3(0, 1, 0), {0.0}, {15.0})};
  const Pose p0 = poseAt(Vec3(L + M, 0, 0), Quat::Identity());
  const auto m = makeMotion(c, p0);
  for (double t : {0.7, 3.5, 5.0}) {
    CAPTURE(t);
    const double a0 = -6.0 * kDeg * std::min(t, 3.5);
    const double a1 = 15.0 * kDeg * t;
    const Vec3 elbow = rotY(a0) * Vec3(L, 0, 0);
    const Vec3 tip = elbow + rotY(a0 + a1) * Vec3(M, 0, 0);
    const ToolState s = m->state(t);
    CHECK((s.pose.position - tip).norm() < 1e-14);
    CHECK(rotationDistance(s.pose.rotation, rotY(a0 + a1)) < 1e-14);
    const std::vector<Pose> jp = jointPoses(c, t);
    REQUIRE(jp.size() == 2);
    CHECK(jp[0].position == Vec3::Zero());
    CHECK((jp[1].position - elbow).norm() < 1e-14);
    CHECK(rotationDistance(jp[0].rotation, rotY(a0)) < 1e-14);
    CHECK(rotationDistance(jp[1].rotation, rotY(a0 + a1)) < 1e-14);
    const double w0 = t < 3.5 ? -6.0 * kDeg : 0.0;
    CHECK((s.angular_velocity - Vec3(0, w0 + 15.0 * kDeg, 0)).norm() < 1e-15);
  }
  checkVelocityIsDerivative(*m, {0.7, 2.0, 4.2});
}

TEST_CASE("joints: velocity of a 3D chain equals the derivative of its pose") {
  MotionConfig c;
  c.type = MotionType::Joints;
  c.joints = {joint(Vec3(0, 0, 0), Vec3(0, 0, 1), {0.0, 1.0}, {30.0, -10.0}),
              joint(Vec3(1, 0, 2), Vec3(0, 1, 0), {0.5}, {-25.0}),
              joint(Vec3(3, 0.5, 1), Vec3(1, 1, 0), {0.0, 2.0}, {40.0, 5.0})};
  const Pose p0 = poseAt(Vec3(4, 1, 0.5), toolFrame(Vec3(0.866, 0, 0.5), Vec3(0, 1, 0)));
  const auto m = makeMotion(c, p0);
  checkVelocityIsDerivative(*m, {0.25, 0.75, 1.3, 2.6, 7.0});
  // A point fixed to the last link moves with the tool: the tool pose in the last joint's
  // frame stays what it was at t = 0.
  const Pose j2 = jointPoses(c, 2.6)[2];
  const ToolState s = m->state(2.6);
  CHECK((s.pose.position - (j2.position + j2.rotation * (p0.position - Vec3(3, 0.5, 1)))).norm() < 1e-13);
  CHECK(rotationDistance(s.pose.rotation, j2.rotation * p0.rotation) < 1e-14);
  // Joint 0 is the base: its pivot never moves, the others ride on it.
  CHECK(jointPoses(c, 2.6)[0].position == Vec3::Zero());
  CHECK((jointPoses(c, 2.6)[1].position - Vec3(1, 0, 2)).norm() > 0.1);
}

TEST_CASE("joints: the angle integrates the rate schedule exactly across rate changes") {
  MotionConfig c;
  c.type = MotionType::Joints;
  // 0 before t = 1, then 10 deg/s until 2, -5 deg/s until 3.5, then 0 for ever... and a
  // final entry that restarts at 2 deg/s from 6.
  c.joints = {joint(Vec3::Zero(), Vec3(0, 0, 1), {1.0, 2.0, 3.5, 6.0}, {10.0, -5.0, 0.0, 2.0})};
  const auto m = makeMotion(c, Pose{});
  auto expected = [](double t) {
    double a = 0;
    if (t > 1) a += 10.0 * (std::min(t, 2.0) - 1.0);
    if (t > 2) a += -5.0 * (std::min(t, 3.5) - 2.0);
    if (t > 6) a += 2.0 * (t - 6.0);
    return a * kDeg;
  };
  for (double t : {0.0, 0.99, 1.0, 1.5, 2.0, 3.0, 3.5, 5.0, 6.0, 8.25}) {
    CAPTURE(t);
    const Quat q = m->state(t).pose.rotation;
    const double a = 2.0 * std::atan2(q.z(), q.w());  // rotation about +z
    CHECK(std::abs(a - expected(t)) < 1e-15);
  }
  // The rate at a change is the new one (right-continuous), zero before the first entry.
  CHECK(m->state(0.5).angular_velocity == Vec3::Zero());
  CHECK(m->state(1.0).angular_velocity.z() == 10.0 * kDeg);
  CHECK(m->state(2.0).angular_velocity.z() == -5.0 * kDeg);
  CHECK(m->state(4.0).angular_velocity.z() == 0.0);
  CHECK(m->state(100.0).angular_velocity.z() == 2.0 * kDeg);
}

TEST_CASE("step state: the velocity that ends the step, or the step's mean where the script changes inside it") {
  // Keyframes: 1 m/s along +x from t = 1 to 3, then 2 m/s along +y until 3.5, then held.
  MotionConfig c;
  c.type = MotionType::Keyframes;
  c.keyframes = {{1.0, poseAt(Vec3(0, 0, 0), Quat::Identity())},
                 {3.0, poseAt(Vec3(2, 0, 0), Quat::Identity())},
                 {3.5, poseAt(Vec3(2, 1, 0), rotY(0.5))}};
  const auto m = makeMotion(c, Pose{});
  // At a key, state() gives the segment after it and stateBefore() the one ending there; the
  // pose is the key's own in both.
  CHECK(m->state(3.0).velocity == Vec3(0, 2, 0));
  CHECK(m->stateBefore(3.0).velocity == Vec3(1, 0, 0));
  CHECK(m->stateBefore(3.0).pose.position == m->state(3.0).pose.position);
  // The last key: held after it, but the step that ends on it moved at the last segment's rate.
  CHECK(m->state(3.5).velocity == Vec3::Zero());
  CHECK(m->stateBefore(3.5).velocity == Vec3(0, 2, 0));
  CHECK((m->stateBefore(3.5).angular_velocity - Vec3(0, 1.0, 0)).norm() < 1e-14);
  CHECK(m->stateBefore(3.6).velocity == Vec3::Zero());
  // Before the first key the tool rests, also just before it.
  CHECK(m->stateBefore(1.0).velocity == Vec3::Zero());
  CHECK(m->stateBefore(1.5).velocity == Vec3(1, 0, 0));
  // Steps that hold no key take stateBefore(t1); a step ending on a key is one of them.
  CHECK(!m->changesWithin(2.5, 3.0));
  CHECK(m->stepState(2.5, 3.0).velocity == Vec3(1, 0, 0));
  CHECK(!m->changesWithin(3.0, 3.25));
  CHECK(m->stepState(3.0, 3.25).velocity == Vec3(0, 2, 0));
  // A step with the last key inside: 0.25 s at 2 m/s and 0.25 s at rest, a mean of 1 m/s
  // along +y (and 0.5 rad about y over 0.5 s: 1 rad/s); its end alone is at rest.
  CHECK(m->changesWithin(3.25, 3.75));
  const ToolState stop = m->stepState(3.25, 3.75);
  CHECK(stop.pose.position == Vec3(2, 1, 0));
  CHECK((stop.velocity - Vec3(0, 1, 0)).norm() < 1e-14);
  CHECK((stop.angular_velocity - Vec3(0, 0.5 * 0.5 / 0.5, 0)).norm() < 1e-14);
  CHECK(m->state(3.75).velocity == Vec3::Zero());
  // A step with the corner at 3.0 inside: the chord from (1.9, 0) to (2, 0.2) over 0.2 s.
  const ToolState corner = m->stepState(2.9, 3.1);
  CHECK((corner.velocity - Vec3(0.5, 1.0, 0)).norm() < 1e-12);
  // A start inside the step: 0.05 s at rest, 0.05 s at 1 m/s.
  CHECK((m->stepState(0.95, 1.05).velocity - Vec3(0.5, 0, 0)).norm() < 1e-12);

  // Joints: the rate changes at 2 (10 -> -5 deg/s) and stops at 3.5.
  MotionConfig j;
  j.type = MotionType::Joints;
  j.joints = {joint(Vec3::Zero(), Vec3(0, 0, 1), {0.0, 2.0, 3.5}, {10.0, -5.0, 0.0})};
  const auto mj = makeMotion(j, poseAt(Vec3(1, 0, 0), Quat::Identity()));
  CHECK(mj->state(2.0).angular_velocity.z() == -5.0 * kDeg);
  CHECK(mj->stateBefore(2.0).angular_velocity.z() == 10.0 * kDeg);
  CHECK(mj->stateBefore(2.0).pose.position == mj->state(2.0).pose.position);
  CHECK(mj->stateBefore(0.0).angular_velocity.z() == 0.0);  // at rest before the schedule
  CHECK(!mj->changesWithin(0.0, 1.0));  // a schedule starting at the step's start
  CHECK(!mj->changesWithin(1.0, 2.0));
  CHECK(mj->stepState(1.9, 2.0).angular_velocity.z() == 10.0 * kDeg);
  CHECK(mj->changesWithin(3.4, 3.6));
  // 0.1 s at -5 deg/s then at rest: a mean of -2.5 deg/s over the step.
  CHECK(std::abs(mj->stepState(3.4, 3.6).angular_velocity.z() - (-2.5 * kDeg)) < 1e-12);
  CHECK(mj->stepState(3.4, 3.6).velocity.norm() > 0.0);
  CHECK(mj->state(3.6).angular_velocity.z() == 0.0);
  // Linear motion has no schedule: its step state is its state.
  MotionConfig l;
  l.type = MotionType::Linear;
  l.velocity = Vec3(1, 0, 0);
  const auto ml = makeMotion(l, Pose{});
  CHECK(!ml->changesWithin(0.0, 10.0));
  CHECK(ml->stepState(0.3, 0.31).velocity == Vec3(1, 0, 0));
}

TEST_CASE("dynamic motion holds the initial pose for the dynamics to integrate") {
  MotionConfig c;
  c.type = MotionType::Dynamic;
  const Pose p0 = poseAt(Vec3(1, 2, 3), rotY(0.3));
  const ToolState s = makeMotion(c, p0)->state(5.0);
  CHECK(s.pose.position == p0.position);
  CHECK(s.velocity == Vec3::Zero());
  CHECK(jointPoses(c, 1.0).empty());
}
