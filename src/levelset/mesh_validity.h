// Whether a triangle mesh can serve as a terrain or a tool (docs/model.md section 3): the
// sign of a mesh's signed distance is meaningful only for a closed, outward-oriented solid or
// for an upward-facing open sheet whose footprint covers the region simulated. A mesh that is
// neither (a box with its top faces missing, an inside-out tool) used to be accepted and gave
// 1.5x the soil or 3.6x the carved volume; these checks refuse it with the reason.
#pragma once

#include <string>
#include <vector>

#include "core/types.h"

namespace terracut {

struct MeshTopology {
  long triangles = 0;
  long boundary_edges = 0;      ///< edges used by one triangle
  long nonmanifold_edges = 0;   ///< edges used by more than two triangles
  long misoriented_edges = 0;   ///< edges traversed twice in the same direction
  double signed_volume = 0.0;   ///< sum of a . (b x c) / 6 [m^3]; > 0 for an outward solid
  double up_area = 0.0;         ///< sum of the triangles' projected areas onto xy, signed by n_z [m^2]
  Aabb bounds;                  ///< [m]
  long components = 0;          ///< connected parts (triangles sharing vertices)
  /// Closed parts of signed volume <= 0 that no other part encloses (a cavity, an inward part
  /// inside an outward one, is allowed): an inverted box floating beside a terrain, or an
  /// inverted copy coincident with a box, which a positive total let through.
  long inverted_components = 0;
  bool closed() const { return boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0; }
};

MeshTopology analyseMesh(const std::vector<Vec3>& vertices, const std::vector<Eigen::Vector3i>& triangles);

/// A tool: closed, consistently oriented, positive signed volume. Throws Error naming `name`.
void checkToolMesh(const MeshTopology& t, const std::string& name);

/// Outward closed parts of a mesh that overlap, or one of which lies inside another: "" when
/// there are none, else e.g. "parts 1 and 2 overlap (a point of part 2 lies inside part 1)".
/// The signed distance of such a mesh takes its sign from the faces inside the union, so a
/// tool carved soil it should not keep (two boxes overlapping by 0.2 m: 6 % of the removed
/// volume left in place). Points of one part on another's surface (abutting parts, a
/// coincident copy) do not count; a cavity (an inward part) is not an outward part.
std::string overlappingParts(const std::vector<Vec3>& vertices, const std::vector<Eigen::Vector3i>& triangles);

/// A terrain: a closed outward solid, or an open, consistently oriented sheet facing up
/// (positive up_area) that, when `grid` is given, covers its x-y extent (bounds and net
/// projected area). Throws Error naming `name` and the reason.
void checkTerrainMesh(const MeshTopology& t, const std::string& name, const Aabb* grid);

}  // namespace terracut
