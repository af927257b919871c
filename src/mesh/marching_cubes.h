// Marching cubes of the zero level set (Lorensen & Cline 1987), on the CPU.
//
// polygonizeCell() is the single source of the case tables: the chunked mesher and the
// slope estimator (one surface sample per cell, cellSurfacePoint(): the mean of the cell's
// edge crossings, which are the mesh's vertices in that cell; paper section "Terrain Slope
// Estimation") both use them, so they agree on every cell.
#pragma once

#include <array>
#include <cstdint>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/types.h"

namespace terracut {

/// Corner order: corner c has offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) in cell units.
/// A corner is inside (soil) when its value is < 0 (values exactly 0 count as air).
/// Writes up to 5 triangles (world positions, counter-clockwise seen from the air side) for
/// the cell whose corner 0 sits at `origin` with spacing dx. Returns the triangle count.
int polygonizeCell(const std::array<float, 8>& values, const Vec3& origin, double dx,
                   std::array<std::array<Vec3, 3>, 5>& triangles);

/// The surface point of a cell (the slope estimator's sample, docs/slope_estimation.md step 3):
/// the mean of the zero crossings on the cell's sign-changing edges, i.e. of the marching-cubes
/// vertices of the cell, each crossing interpolated linearly from the edge's lower corner (in
/// double, so that a crossing seen from the other end is the same point to round-off). Unlike
/// the mean of the triangles' centroids it does not depend on how the case table splits a
/// polygon into triangles, so it is invariant under the cube's 48 symmetries: a scene rotated
/// or mirrored by a symmetry of the grid has its samples rotated or mirrored with it. The
/// cell's centre when no edge changes sign (mask 0 or 255).
Vec3 cellSurfacePoint(const std::array<float, 8>& values, const Vec3& origin, double dx);

/// Corner sign mask: bit c set when corner c is inside. 0 and 255: no surface in the cell.
/// (SSE2: two compares and two sign masks instead of eight compares; the slope march takes
/// one per cell it reads. The same results: -0 and NaN are not inside in either.)
inline int cellMask(const std::array<float, 8>& v) {
#if defined(__SSE2__)
  const __m128 zero = _mm_setzero_ps();
  const int lo = _mm_movemask_ps(_mm_cmplt_ps(_mm_loadu_ps(v.data()), zero));
  const int hi = _mm_movemask_ps(_mm_cmplt_ps(_mm_loadu_ps(v.data() + 4), zero));
  return lo | (hi << 4);
#else
  int m = 0;
  for (int c = 0; c < 8; ++c) m |= (v[c] < 0.0f) << c;
  return m;
#endif
}

namespace detail {
// Case tables (generated at compile time in marching_cubes.cpp, see the comment there).
// Edge e joins corners kMcEdgeCorners[e][0] (the lower one) and kMcEdgeCorners[e][1]; it runs
// along axis e / 4 (edges 0-3 along x, 4-7 along y, 8-11 along z).
extern const std::array<std::array<uint8_t, 2>, 12> kMcEdgeCorners;
/// Per corner mask: bit e set when edge e changes sign.
extern const std::array<uint16_t, 256> kMcEdgeMask;
/// Per corner mask: up to 5 triangles as edge indices, -1 terminated (at most 15 entries).
extern const std::array<std::array<int8_t, 16>, 256> kMcTriangles;
}  // namespace detail

}  // namespace terracut
