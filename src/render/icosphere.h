// Unit icosphere: the one sphere mesh that particles are drawn from (instanced).
#pragma once

#include "mesh/triangle_mesh.h"

namespace terracut {

/// Icosahedron subdivided `subdivisions` times (0..6) and projected onto the unit sphere:
/// 10 * 4^n + 2 vertices, 20 * 4^n triangles, normals = positions, counter-clockwise seen
/// from outside. Throws Error outside 0..6.
TriangleMesh icosphere(int subdivisions);

}  // namespace terracut
