// Kinematic tool motion (docs/model.md section 10). Every script gives the pose and its exact time
// derivative (velocity of the tool origin, world angular velocity), so that slices get the
// true tool velocity (docs/model.md section 2, step 5) rather than a finite difference.
#include "scene/motion.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace terracut {
namespace {

// Rotation by the rotation vector w (angle |w| about w / |w|).
Quat expMap(const Vec3& w) {
  const double a = w.norm();
  if (a < 1e-300) return Quat::Identity();
  return Quat(Eigen::AngleAxisd(a, w / a));
}

// Rotation vector of q (the shortest one: angle in [0, pi]).
Vec3 logMap(Quat q) {
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-300) return Vec3::Zero();
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() * (angle / s);
}

// ---- linear: x(t) = x0 + v t, R(t) = exp(omega t) R0 about the moving origin ----
class LinearMotion final : public Motion {
 public:
  LinearMotion(const MotionConfig& c, const Pose& initial)
      : v_(c.velocity), w_(c.angular_velocity), initial_(initial) {}
  ToolState state(double t) const override {
    ToolState s;
    s.pose.position = initial_.position + v_ * t;
    s.pose.rotation = (expMap(w_ * t) * initial_.rotation).normalized();
    s.velocity = v_;
    s.angular_velocity = w_;
    return s;
  }

 private:
  Vec3 v_, w_;
  Pose initial_;
};

// ---- keyframes: position lerp, rotation slerp (constant angular velocity per segment) ----
class KeyframeMotion final : public Motion {
 public:
  explicit KeyframeMotion(const MotionConfig& c) : keys_(c.keyframes) {
    if (keys_.empty()) throw Error("keyframes motion needs at least one keyframe");
    for (size_t i = 1; i < keys_.size(); ++i) {
      if (!(keys_[i].t > keys_[i - 1].t)) throw Error("keyframe times must increase");
    }
  }
  ToolState state(double t) const override {
    ToolState s;
    if (t <= keys_.front().t) {
      s.pose = keys_.front().pose;
      return s;
    }
    if (t >= keys_.back().t) {
      s.pose = keys_.back().pose;
      return s;
    }
    // Segment i: keys_[i].t <= t < keys_[i+1].t.
    const auto it = std::upper_bound(keys_.begin(), keys_.end(), t,
                                     [](double x, const Keyframe& k) { return x < k.t; });
    const Keyframe& a = *(it - 1);
    const Keyframe& b = *it;
    const double span = b.t - a.t;
    const double u = (t - a.t) / span;
    // Slerp written as R(u) = exp(u r) Ra with r = log(Rb Ra^-1): its world angular
    // velocity is r / span, constant over the segment.
    const Vec3 r = logMap(b.pose.rotation * a.pose.rotation.conjugate());
    s.pose.position = a.pose.position + u * (b.pose.position - a.pose.position);
    s.pose.rotation = (expMap(u * r) * a.pose.rotation).normalized();
    segmentVelocity(a, b, &s);
    return s;
  }
  ToolState stateBefore(double t) const override {
    ToolState s = state(t);  // the pose is continuous: the key's own pose at a key
    if (t <= keys_.front().t || t > keys_.back().t) return s;
    // Segment i: keys_[i].t < t <= keys_[i+1].t.
    const auto it = std::lower_bound(keys_.begin(), keys_.end(), t,
                                     [](const Keyframe& k, double x) { return k.t < x; });
    segmentVelocity(*(it - 1), *it, &s);
    return s;
  }
  bool changesWithin(double t0, double t1) const override {
    const auto it = std::upper_bound(keys_.begin(), keys_.end(), t0,
                                     [](double x, const Keyframe& k) { return x < k.t; });
    return it != keys_.end() && it->t < t1;
  }

 private:
  static void segmentVelocity(const Keyframe& a, const Keyframe& b, ToolState* s) {
    const double span = b.t - a.t;
    s->velocity = (b.pose.position - a.pose.position) / span;
    s->angular_velocity = logMap(b.pose.rotation * a.pose.rotation.conjugate()) / span;
  }
  std::vector<Keyframe> keys_;
};

// Joint angle at t [rad]: the exact integral of the piecewise-constant schedule (rate i from
// t_i to t_{i+1}, the last for ever, 0 before t_0); *rate receives the rate just after t, or
// with `before` the rate just before t (at t = t_i: rate i - 1).
double jointAngle(const JointConfig& j, double t, double* rate, bool before = false) {
  double angle = 0.0;
  double current = 0.0;
  const size_t n = j.schedule_t.size();
  for (size_t i = 0; i < n && t >= j.schedule_t[i]; ++i) {
    const double end = i + 1 < n ? std::min(t, j.schedule_t[i + 1]) : t;
    angle += j.schedule_rate[i] * (end - j.schedule_t[i]);
    if (!before || t > j.schedule_t[i]) current = j.schedule_rate[i];
  }
  if (rate) *rate = current;
  return angle;
}

struct ChainState {
  std::vector<Pose> joints;   ///< per joint: current pivot, rotation of the link it drives
  Pose transform;             ///< x(t) = transform.toWorld(x(0)) for points fixed to the last link
  Vec3 omega = Vec3::Zero();  ///< angular velocity of the last link [rad/s]
  std::vector<Vec3> axes;     ///< current joint axes
  std::vector<double> rates;  ///< current joint rates [rad/s]
};

// Product of exponentials: T(t) = R_0(th_0) ... R_{n-1}(th_{n-1}), each R_j about the joint's
// t = 0 axis through its t = 0 pivot. Joint j's current pivot and axis are those moved by
// R_0 ... R_{j-1}.
ChainState evalChain(const std::vector<JointConfig>& joints, double t, bool before = false) {
  ChainState c;
  Quat q = Quat::Identity();
  Vec3 p = Vec3::Zero();  // transform: x -> q x + p
  for (const JointConfig& j : joints) {
    double rate = 0.0;
    const double angle = jointAngle(j, t, &rate, before);
    const Vec3 pivot = q * j.pivot + p;
    const Vec3 axis = q * j.axis;
    // Compose with R_j: x -> Rj (x - pivot0) + pivot0.
    const Quat rj(Eigen::AngleAxisd(angle, j.axis));
    p = q * (j.pivot - rj * j.pivot) + p;
    q = (q * rj).normalized();
    Pose jp;
    jp.position = pivot;
    jp.rotation = q;
    c.joints.push_back(jp);
    c.axes.push_back(axis);
    c.rates.push_back(rate);
    c.omega += rate * axis;
  }
  c.transform.position = p;
  c.transform.rotation = q;
  return c;
}

// ---- joints: the tool rides on the last link ----
class JointMotion final : public Motion {
 public:
  JointMotion(const MotionConfig& c, const Pose& initial) : joints_(c.joints), initial_(initial) {
    if (joints_.empty()) throw Error("joints motion needs at least one joint");
    for (const JointConfig& j : joints_) {
      if (j.schedule_t.size() != j.schedule_rate.size()) {
        throw Error("joint schedule: times and rates differ in count");
      }
    }
  }
  ToolState state(double t) const override { return stateOf(evalChain(joints_, t)); }
  ToolState stateBefore(double t) const override { return stateOf(evalChain(joints_, t, true)); }
  bool changesWithin(double t0, double t1) const override {
    for (const JointConfig& j : joints_) {
      for (double ti : j.schedule_t) {
        if (ti > t0 && ti < t1) return true;
      }
    }
    return false;
  }

 private:
  ToolState stateOf(const ChainState& c) const {
    ToolState s;
    s.pose.position = c.transform.toWorld(initial_.position);
    s.pose.rotation = (c.transform.rotation * initial_.rotation).normalized();
    s.angular_velocity = c.omega;
    for (size_t j = 0; j < joints_.size(); ++j) {
      s.velocity += c.rates[j] * c.axes[j].cross(s.pose.position - c.joints[j].position);
    }
    return s;
  }
  std::vector<JointConfig> joints_;
  Pose initial_;
};

// ---- dynamic: the kinematic script is the initial pose at rest; the dynamics of docs/model.md
// section 8 integrate the body from there.
class RestMotion final : public Motion {
 public:
  explicit RestMotion(const Pose& initial) : initial_(initial) {}
  ToolState state(double) const override {
    ToolState s;
    s.pose = initial_;
    return s;
  }

 private:
  Pose initial_;
};

}  // namespace

ToolState Motion::stepState(double t0, double t1) const {
  ToolState s = stateBefore(t1);
  if (!changesWithin(t0, t1) || !(t1 > t0)) return s;
  const Pose start = state(t0).pose;
  const double span = t1 - t0;
  s.velocity = (s.pose.position - start.position) / span;
  s.angular_velocity = logMap(s.pose.rotation * start.rotation.conjugate()) / span;
  return s;
}

std::unique_ptr<Motion> makeMotion(const MotionConfig& config, const Pose& initial) {
  switch (config.type) {
    case MotionType::Linear: return std::make_unique<LinearMotion>(config, initial);
    case MotionType::Keyframes: return std::make_unique<KeyframeMotion>(config);
    case MotionType::Joints: return std::make_unique<JointMotion>(config, initial);
    case MotionType::Dynamic: return std::make_unique<RestMotion>(initial);
  }
  throw Error("makeMotion: invalid motion type " + std::to_string(static_cast<int>(config.type)));
}

std::vector<Pose> jointPoses(const MotionConfig& config, double t) {
  if (config.type != MotionType::Joints) return {};
  return evalChain(config.joints, t).joints;
}

}  // namespace terracut
