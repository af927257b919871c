// A scene: everything one run needs, loaded from a JSON file (docs/model.md section 10) and validated
// strictly against the schema in scene/schema.cpp (unknown keys, wrong types, out-of-range
// values and missing files are SceneErrors naming the key path). The same schema generates
// docs/scene_keys.md (`terracut keys --markdown`), so the docs cannot drift from the loader.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/motion_config.h"
#include "core/types.h"
#include "cutting/cutting_config.h"
#include "cutting/soil_params.h"
#include "levelset/grid_config.h"
#include "levelset/terrain_config.h"
#include "levelset/tool_shape_config.h"
#include "particles/particle_config.h"
#include "render/render_config.h"

namespace terracut {

struct ToolConfig {
  ToolShapeConfig shape;
  PoseConfig pose;
  MotionConfig motion;
};

struct Scene {
  std::string name = "scene";
  std::string description;
  double dt = 0.01;                    ///< [s]
  double duration = 1.0;               ///< [s]
  Vec3 gravity = Vec3(0, 0, -9.81);    ///< [m/s^2]
  GridConfig grid;
  TerrainConfig terrain;
  SoilParams soil;
  ToolConfig tool;
  CuttingConfig cutting;
  ParticleConfig particles;
  RenderConfig render;
  std::string source_path;             ///< the scene file (for relative asset paths)

  /// ceil(duration / dt), at least 1; throws SceneError (naming dt and duration) above
  /// kMaxSteps.
  std::int64_t stepCount() const;
};

/// Most steps one run may take (docs/scene_keys.md): 10^7 steps of the smallest grids take
/// hours and their log is gigabytes; the cap turns a mistyped dt into an immediate error.
constexpr std::int64_t kMaxSteps = 10'000'000;
/// Most grid vertices along one axis (the grid indexes vertices with int).
constexpr std::int64_t kMaxGridVerticesPerAxis = 1'000'000;
/// Most FEE slices across one tool (cutting.slice_width against the tool's width).
constexpr std::int64_t kMaxSlices = 100'000;
/// Most pixels of one frame: 4096 x 4096; with 4x multisampling the renderer's buffers take
/// about 0.6 GB there.
constexpr std::int64_t kMaxFramePixels = 4096LL * 4096LL;

/// The slice width against a tool `tool_width` wide [m] (along its local x, the width axis):
/// at most twice the width and at most kMaxSlices slices across it. Throws SceneError naming
/// cutting.slice_width; `what` follows "the ... m wide tool" in the message. The loader checks
/// plates, boxes and buckets; a mesh tool's width is known once its file is read (Simulation).
void checkSliceWidth(const Scene& s, double tool_width, const std::string& what);

/// Load and validate a scene file, applying `--set key.path=value` overrides (value parsed
/// as JSON, or taken as a string when it is not valid JSON). Throws SceneError.
Scene loadScene(const std::string& path, const std::vector<std::string>& overrides = {});
/// Same from the text of a scene file; `path` names it in messages, `base_dir` resolves
/// relative asset paths. The text is checked for nesting depth and overflowing numbers
/// (scene/json_text_check.h) before it is parsed.
Scene loadSceneText(const std::string& text, const std::string& path, const std::string& base_dir,
                    const std::vector<std::string>& overrides = {});
/// Same from an already-parsed document (base_dir resolves relative asset paths).
Scene loadSceneJson(const nlohmann::json& doc, const std::string& base_dir,
                    const std::vector<std::string>& overrides = {});
/// Every key with its value, defaults filled in (written as scene.resolved.json).
nlohmann::json resolvedJson(const Scene& scene);
/// Markdown table of every key: path, type, unit, default, range, meaning.
std::string sceneKeysMarkdown();

}  // namespace terracut
