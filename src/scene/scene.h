// A scene: everything one run needs, loaded from a JSON file (SPEC section 10) and validated
// strictly against the schema in scene/schema.cpp (unknown keys, wrong types, out-of-range
// values and missing files are SceneErrors naming the key path). The same schema generates
// docs/scene_keys.md (`terracut keys --markdown`), so the docs cannot drift from the loader.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/types.h"
#include "cutting/fee.h"
#include "levelset/volume.h"

namespace terracut {

struct GridConfig {
  double dx = 0.05;                    ///< grid spacing [m]
  Vec3 min = Vec3(-2, -4, -2);         ///< [m]
  Vec3 max = Vec3(8, 4, 1);            ///< [m]
  VolumeEstimator volume = VolumeEstimator::Centered;
};

struct TerrainConfig {
  std::string type = "plane";          ///< plane | dome | heightmap | mesh
  double height = 0.0;                 ///< ground plane height [m]
  Vec2 center = Vec2::Zero();          ///< dome centre (x, y) [m]
  double radius = 2.0;                 ///< dome base radius [m]
  double dome_height = 1.0;            ///< dome cap height [m]
  std::string path;                    ///< heightmap image / OBJ, absolute after loading
  Vec2 size = Vec2(10, 10);            ///< heightmap extent [m]
  Vec2 height_range = Vec2(0, 1);      ///< heightmap grey 0 -> z0, 1 -> z1 [m]
};

struct ToolShapeConfig {
  std::string type = "plate";          ///< plate | box | mesh
  double width = 5.0;                  ///< [m]
  double length = 2.5;                 ///< [m]
  double thickness = 0.05;             ///< [m]
  Vec3 box_min = Vec3(-2.5, 0, -0.05); ///< box: local min corner [m]
  Vec3 box_max = Vec3(2.5, 2.5, 0);    ///< box: local max corner [m]
  std::string path;                    ///< mesh: OBJ, absolute after loading
};

struct PoseConfig {
  Vec3 position = Vec3(0, 0, -0.5);    ///< tool origin (centre of the cutting edge) [m]
  Vec3 normal = Vec3(0.866, 0, 0.5);   ///< front normal (+z local)
  Vec3 width_axis = Vec3(0, 1, 0);     ///< width axis (+x local)
  Pose pose() const;                   ///< as a rigid pose (toolFrame)
};

struct Keyframe {
  double t = 0.0;                      ///< [s]
  Pose pose;
};

struct JointConfig {
  Vec3 pivot = Vec3::Zero();           ///< world position of the joint axis at t = 0 [m]
  Vec3 axis = Vec3(0, 1, 0);           ///< unit axis (world at t = 0)
  /// Piecewise-constant rate schedule: rate[i] [rad/s] applies from t[i] until t[i+1].
  std::vector<double> schedule_t;      ///< [s]
  std::vector<double> schedule_rate;   ///< [rad/s]
};

struct MotionConfig {
  std::string type = "linear";         ///< linear | keyframes | joints | dynamic
  Vec3 velocity = Vec3(1, 0, 0);       ///< linear [m/s]
  Vec3 angular_velocity = Vec3::Zero();///< linear [rad/s]
  std::vector<Keyframe> keyframes;
  std::vector<JointConfig> joints;     ///< base first; the tool is fixed to the last
  // dynamic (SPEC section 8): filled by the dynamics work
  double mass = 2000.0;                ///< [kg]
  Vec3 drive_force = Vec3(1e5, 0, 0);  ///< constant drive on the centre of mass, world [N]
  Vec3 drive_torque = Vec3::Zero();    ///< constant drive torque, world [N m]
  bool hold_weight = true;             ///< the machine carries the tool's weight
  bool lock_rotation = true;           ///< the machine holds the tool's orientation
};

struct ToolConfig {
  ToolShapeConfig shape;
  PoseConfig pose;
  MotionConfig motion;
};

struct CuttingConfig {
  bool enabled = true;                 ///< compute FEE forces
  double slice_width = 0.1;            ///< w_s [m]
  double slope_decay = 0.5;            ///< weight decay length of the slope-line fit [m]
  double slope_march = 3.0;            ///< how far the march may go from the tool [m]
  bool log_slices = false;             ///< per-slice records in forces.json
};

struct ParticleConfig {
  bool enabled = false;
  double radius = 0.1;                 ///< [m]
  double density = 1800.0;             ///< [kg/m^3]
  int max_count = 5000;
  double friction = 0.6;
  double rest_speed = 0.05;            ///< merge when slower than this [m/s] ...
  double rest_time = 0.5;              ///< ... for this long [s]
  // Added by the particles module (particles/particle_system.h):
  double rolling_friction = 0.02;      ///< rolling resistance lever arm of every contact [m]
  double spawn_gap = 0.01;             ///< clearance of a new particle from tool, soil, others [m]
  int spawn_layers = 4;                ///< layers of spawn spots stacked above a wedge
  int solver_iterations = 10;          ///< Bullet sequential-impulse iterations per step
  int substeps = 1;                    ///< Bullet steps of dt / substeps per simulation step
};

struct CameraConfig {
  Vec3 eye = Vec3(-6, -8, 5);          ///< [m]
  Vec3 target = Vec3(2, 0, 0);         ///< [m]
  Vec3 up = Vec3(0, 0, 1);
  double fov_deg = 45.0;               ///< vertical field of view [deg]
};

struct RenderConfig {
  bool enabled = false;
  int width = 1280;                    ///< [px]
  int height = 720;                    ///< [px]
  int every = 5;                       ///< render one frame every N steps
  CameraConfig camera;
  bool slope_lines = true;
  bool ground_grid = true;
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
