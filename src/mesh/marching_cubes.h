// Marching cubes of the zero level set (Lorensen & Cline 1987), on the CPU.
//
// polygonizeCell() is the single source of the case tables: the chunked mesher and the
// slope estimator (one surface sample per cell = mean of its triangle centroids, paper
// section "Terrain Slope Estimation") both use it, so they agree on every cell.
#pragma once

#include <array>

#include "core/types.h"

namespace terracut {

/// Corner order: corner c has offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) in cell units.
/// A corner is inside (soil) when its value is < 0 (values exactly 0 count as air).
/// Writes up to 5 triangles (world positions, counter-clockwise seen from the air side) for
/// the cell whose corner 0 sits at `origin` with spacing dx. Returns the triangle count.
int polygonizeCell(const std::array<float, 8>& values, const Vec3& origin, double dx,
                   std::array<std::array<Vec3, 3>, 5>& triangles);

/// Corner sign mask: bit c set when corner c is inside. 0 and 255: no surface in the cell.
inline int cellMask(const std::array<float, 8>& v) {
  int m = 0;
  for (int c = 0; c < 8; ++c) m |= (v[c] < 0.0f) << c;
  return m;
}

}  // namespace terracut
