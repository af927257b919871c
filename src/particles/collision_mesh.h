// A lighter terrain collision mesh for the particles (docs/model.md section 6, particle speed).
//
// The mesher's chunk meshes have a triangle per half grid cell (dx = 0.05 m), far finer than
// the particles (r = 0.1 m): a sphere resting on flat soil overlaps ~40-60 triangles, and
// Bullet's sphere-vs-mesh test runs a narrowphase per triangle. Most terrain chunks are
// planar (the untouched surface), so a chunk whose triangles all lie in one plane and form
// one disk with a convex outline is replaced by a fan over that outline (collinear outline
// vertices dropped): 2 triangles for a full flat chunk instead of 2 C^2.
//
// Why this is exact: the fan covers the same planar region as the original triangles (same
// plane, same outline, the area is checked), so the collision surface does not change; the
// neighbouring chunks' vertices on a shared outline edge lie on that straight edge, so the
// T-junctions this creates leave no gap (up to float round-off, far below Bullet's margins).
// Any chunk that fails a check (not planar, folded, holes, several pieces, concave outline)
// is kept unchanged.
#pragma once

#include "mesh/triangle_mesh.h"

namespace terracut {

/// If `mesh` is one planar disk (every vertex within `plane_tol` [m] of one plane, every
/// non-degenerate triangle facing the same way, one boundary loop, convex outline) write
/// the fan triangulation of its outline into `out` (positions and indices only) and return
/// true; otherwise leave `out` untouched and return false.
bool simplifyPlanarChunk(const TriangleMesh& mesh, TriangleMesh& out, double plane_tol = 1e-5);

}  // namespace terracut
