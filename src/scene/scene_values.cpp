// Poses, keyframes, joint chains and asset paths of the scene file (docs/scene_keys.md).
// Every conversion is exact in both directions: resolvedJson round-trips bit for bit.
#include "scene/scene_values.h"

#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "scene/schema.h"

namespace terracut::scene_values {

namespace fs = std::filesystem;
using nlohmann::json;
using schema::degFromRad;
using schema::radFromDeg;

namespace {

// Normalise, but keep a vector that is already unit to rounding as it is: normalising twice
// is not idempotent in floating point, and resolvedJson must round-trip exactly.
template <class V>
V stableNormalized(const V& v) {
  const double n2 = v.squaredNorm();
  return std::abs(n2 - 1.0) <= 1e-14 ? v : V(v / std::sqrt(n2));
}

std::string index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

Quat rpyToQuat(const Vec3& rpy_deg) {
  const Quat q = Eigen::AngleAxisd(radFromDeg(rpy_deg.z()), Vec3::UnitZ()) *
                 Eigen::AngleAxisd(radFromDeg(rpy_deg.y()), Vec3::UnitY()) *
                 Eigen::AngleAxisd(radFromDeg(rpy_deg.x()), Vec3::UnitX());
  return q.normalized();
}

Quat quatFrom(const json& j, const std::string& path) {
  Quat q(j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>());
  if (!(q.squaredNorm() > 1e-24)) throw SceneError(path, "quaternion has zero length");
  q.coeffs() = stableNormalized(Eigen::Vector4d(q.coeffs()));
  return q;
}

void checkFrame(const Vec3& normal, const Vec3& width_axis, const std::string& path) {
  if (!(normal.norm() > 1e-12)) throw SceneError(path + ".normal", "must not be zero");
  if (!(width_axis.norm() > 1e-12)) throw SceneError(path + ".width_axis", "must not be zero");
  if (!(normal.cross(width_axis).norm() > 1e-6 * normal.norm() * width_axis.norm())) {
    throw SceneError(path + ".width_axis", "is parallel to the normal " + json(arr(normal)).dump());
  }
}

}  // namespace

json arr(const Vec2& v) { return json::array({v.x(), v.y()}); }
json arr(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json arr(const Quat& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }
Vec2 vec2(const json& j) { return Vec2(j[0].get<double>(), j[1].get<double>()); }
Vec3 vec3(const json& j) { return Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }

PoseConfig readPose(const json& j, const PoseConfig& base, const std::string& path) {
  PoseConfig p = base;
  if (j.contains("position")) p.position = vec3(j["position"]);
  if (j.contains("rpy_deg") || j.contains("quat")) {
    const Quat q = j.contains("rpy_deg") ? rpyToQuat(vec3(j["rpy_deg"])) : quatFrom(j["quat"], path + ".quat");
    p.normal = q * Vec3::UnitZ();
    p.width_axis = q * Vec3::UnitX();
  } else {
    if (j.contains("normal")) p.normal = vec3(j["normal"]);
    if (j.contains("width_axis")) p.width_axis = vec3(j["width_axis"]);
  }
  checkFrame(p.normal, p.width_axis, path);
  return p;
}

std::vector<Keyframe> readKeyframes(const json& ks, const PoseConfig& tool_pose) {
  std::vector<Keyframe> out;
  for (size_t i = 0; i < ks.size(); ++i) {
    const std::string kp = index("tool.motion.keyframes", i);
    Keyframe k;
    k.t = ks[i]["t"].get<double>();
    if (i > 0 && !(k.t > out.back().t)) {
      throw SceneError(kp + ".t", schema::formatNumber(k.t) + " is not after the previous keyframe's t (" +
                                      schema::formatNumber(out.back().t) + ")");
    }
    const json pose = ks[i].value("pose", json::object());
    const PoseConfig pc = readPose(pose, tool_pose, kp + ".pose");
    k.pose.position = pc.position;
    // A quaternion is kept as given (normalised) so that resolvedJson, which writes
    // keyframe orientations as quat, reproduces it exactly.
    k.pose.rotation = pose.contains("quat") ? quatFrom(pose["quat"], kp + ".pose.quat") : pc.pose().rotation;
    out.push_back(k);
  }
  return out;
}

json writeKeyframes(const std::vector<Keyframe>& ks) {
  json out = json::array();
  for (const Keyframe& k : ks) {
    out.push_back({{"t", k.t}, {"pose", {{"position", arr(k.pose.position)}, {"quat", arr(k.pose.rotation)}}}});
  }
  return out;
}

std::vector<JointConfig> readJoints(const json& js) {
  std::vector<JointConfig> out;
  for (size_t i = 0; i < js.size(); ++i) {
    const std::string jp = index("tool.motion.joints", i);
    JointConfig jc;
    jc.pivot = vec3(js[i]["pivot"]);
    const Vec3 axis = vec3(js[i]["axis"]);
    if (!(axis.norm() > 1e-12)) throw SceneError(jp + ".axis", "must not be zero");
    jc.axis = stableNormalized(axis);
    const json& rs = js[i]["rates"];
    for (size_t r = 0; r < rs.size(); ++r) {
      const double t = rs[r]["t"].get<double>();
      if (r > 0 && !(t > jc.schedule_t.back())) {
        throw SceneError(index(jp + ".rates", r) + ".t",
                         schema::formatNumber(t) + " is not after the previous entry's t (" +
                             schema::formatNumber(jc.schedule_t.back()) + ")");
      }
      jc.schedule_t.push_back(t);
      jc.schedule_rate.push_back(radFromDeg(rs[r]["rate_deg_s"].get<double>()));
    }
    out.push_back(jc);
  }
  return out;
}

json writeJoints(const std::vector<JointConfig>& js) {
  json out = json::array();
  for (const JointConfig& jc : js) {
    json rates = json::array();
    for (size_t i = 0; i < jc.schedule_t.size(); ++i) {
      rates.push_back({{"t", jc.schedule_t[i]}, {"rate_deg_s", degFromRad(jc.schedule_rate[i])}});
    }
    out.push_back({{"pivot", arr(jc.pivot)}, {"axis", arr(jc.axis)}, {"rates", rates}});
  }
  return out;
}

std::string resolveAsset(const std::string& given, const std::string& base_dir, const std::string& key) {
  fs::path p(given);
  if (p.is_relative()) p = fs::path(base_dir.empty() ? "." : base_dir) / p;
  p = fs::absolute(p).lexically_normal();
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) {
    // Say what is there: "not found" for a folder or a device sent users looking for a typo.
    const fs::file_status st = fs::status(p, ec);
    const std::string what = !fs::exists(st)         ? "file not found: "
                             : fs::is_directory(st) ? "is a folder, not a file: "
                                                    : "is not a regular file (a device, pipe or socket): ";
    throw SceneError(key, what + p.string() + " (given \"" + given + "\", relative to the scene file's directory)");
  }
  return p.string();
}

}  // namespace terracut::scene_values
