// What one frame shows: the camera, meshes (soil chunks, the tool, machine parts),
// particles as spheres and the white slope-line overlay (docs/model.md section 7, paper Figure 3).
// Plain data with no OpenGL in it, so the step loop can fill it without GL headers.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/types.h"
#include "mesh/triangle_mesh.h"

namespace terracut {

class ToolShape;

/// Colours are display (sRGB) values in [0, 1].
inline const Eigen::Vector3f kSoilColour{0.80f, 0.67f, 0.48f};      ///< warm sand
inline const Eigen::Vector3f kToolColour{0.80f, 0.10f, 0.10f};      ///< the red blade
inline const Eigen::Vector3f kPartColour{0.55f, 0.57f, 0.60f};      ///< machine steel grey
inline const Eigen::Vector3f kParticleColour{0.55f, 0.38f, 0.22f};  ///< brownish clods
inline const Eigen::Vector3f kLineColour{1.0f, 1.0f, 1.0f};         ///< slope lines

struct Camera {
  Eigen::Vector3f eye{-6.0f, -8.0f, 5.0f};   ///< [m]
  Eigen::Vector3f target{2.0f, 0.0f, 0.0f};  ///< [m]
  Eigen::Vector3f up{0.0f, 0.0f, 1.0f};      ///< need not be orthogonal to the view direction
  float fov_deg = 45.0f;                     ///< vertical field of view [deg]
};

/// How a mesh is shaded. Soil uses the mesh's normals (from the SDF gradient) plus the
/// contour and grid cues; tools and parts are shaded with flat per-face normals (taken from
/// screen-space derivatives, so their meshes need no normals).
enum class DrawKind : uint8_t { Soil, Tool, Part };

struct MeshDraw {
  const TriangleMesh* mesh = nullptr;  ///< must stay alive until render() returns
  Eigen::Vector3f colour = kSoilColour;
  Eigen::Matrix4f model = Eigen::Matrix4f::Identity();  ///< local -> world
  DrawKind kind = DrawKind::Soil;
  /// GPU cache: a non-zero key keeps the uploaded buffers between frames, and they are
  /// re-uploaded only when `version` differs from the version seen last time under that
  /// key (e.g. key = chunk index + 1, version = the chunk's block version). Key 0 uploads
  /// the mesh for this frame only. Keys are the caller's namespace: one key, one mesh.
  uint64_t cache_key = 0;
  uint64_t version = 0;
};

struct SphereDraw {
  Eigen::Vector3f centre;  ///< [m]
  float radius;            ///< [m]
  Eigen::Vector3f colour = kParticleColour;
};

struct LineDraw {
  Eigen::Vector3f a, b;  ///< end points [m]
  Eigen::Vector3f colour = kLineColour;
};

struct FrameScene {
  Camera camera;
  std::vector<MeshDraw> meshes;
  std::vector<SphereDraw> spheres;  ///< drawn instanced from one icosphere
  std::vector<LineDraw> lines;
  /// Lines are depth-tested after being pulled towards the eye by this fraction of their
  /// distance, so a slope line lying on the soil does not flicker in and out of it. Parts
  /// still hidden (a least-squares slope line dipping under a convex surface, lines behind
  /// the tool) are drawn again blended at hidden_line_opacity, the hidden-line style of a
  /// figure: every line reads, and what is in front is solid. lines_on_top draws them all
  /// solid over everything.
  float line_depth_bias = 0.01f;
  float hidden_line_opacity = 0.35f;  ///< [0, 1]; 0 hides what is hidden
  bool lines_on_top = false;
  float line_width_px = 0.0f;  ///< [px]; 0 = automatic, max(1.5, image height / 300)
  /// Faint 1 m grid lines in x and y on the soil's near-horizontal faces: a scale for the
  /// reader of a still frame. Contour lines every contour_spacing [m] are always drawn.
  bool ground_grid = true;
  float grid_spacing = 1.0f;      ///< [m]
  float contour_spacing = 0.25f;  ///< [m]; 0 disables the contour lines
};

/// Column-major 4x4 rigid transform of a pose (local -> world), for MeshDraw::model.
Eigen::Matrix4f poseMatrix(const Pose& pose);

/// The tool's triangles (ToolShape::triangles, local coordinates) as a TriangleMesh without
/// normals: draw it with kind Tool and model = poseMatrix(pose).
TriangleMesh toolMesh(const ToolShape& shape);

}  // namespace terracut
