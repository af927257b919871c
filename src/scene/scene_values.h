// Conversions of the scene keys that are more than one value (poses, keyframes, joint
// chains, asset paths), shared by the key table (schema_table.cpp) that binds them.
// Internal to the scene module.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "scene/scene.h"

namespace terracut::scene_values {

nlohmann::json arr(const Vec2& v);
nlohmann::json arr(const Vec3& v);
nlohmann::json arr(const Quat& q);  ///< [w, x, y, z]
Vec2 vec2(const nlohmann::json& j);
Vec3 vec3(const nlohmann::json& j);

/// A pose object (position; normal/width_axis, rpy_deg or quat); absent keys from `base`.
PoseConfig readPose(const nlohmann::json& j, const PoseConfig& base, const std::string& path);
/// tool.motion.keyframes (poses inherit `tool_pose`) and its resolved form.
std::vector<Keyframe> readKeyframes(const nlohmann::json& j, const PoseConfig& tool_pose);
nlohmann::json writeKeyframes(const std::vector<Keyframe>& ks);
/// tool.motion.joints and its resolved form.
std::vector<JointConfig> readJoints(const nlohmann::json& j);
nlohmann::json writeJoints(const std::vector<JointConfig>& js);
/// An asset path relative to base_dir, made absolute; SceneError(key) when it is no file.
std::string resolveAsset(const std::string& given, const std::string& base_dir, const std::string& key);

}  // namespace terracut::scene_values
