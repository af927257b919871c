// Test and bench helpers for carving: a flat ground written straight into the grid, the soil
// volume summed vertex by vertex, and the analytic swept volume of a plate cutting flat ground.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/polygon2d.h"
#include "core/types.h"
#include "levelset/sparse_grid.h"
#include "levelset/volume.h"

namespace terracut::testing {

/// Soil below z = h: f = z - h clamped to the band; whole blocks beyond the band are uniform.
inline void fillFlat(SparseGrid& g, double h) {
  constexpr int B = SparseGrid::kBlock;
  const double dx = g.dx();
  const Vec3i& bd = g.blockDims();
  for (int bk = 0; bk < bd.z(); ++bk) {
    const double z0 = g.origin().z() + dx * bk * B, z1 = z0 + dx * (B - 1);
    for (int bj = 0; bj < bd.y(); ++bj)
      for (int bi = 0; bi < bd.x(); ++bi) {
        if (z1 <= h - dx) { g.setBlockUniform(bi, bj, bk, SparseGrid::BlockState::Soil); continue; }
        if (z0 >= h + dx) { g.setBlockUniform(bi, bj, bk, SparseGrid::BlockState::Air); continue; }
        for (int k = bk * B; k < std::min(g.dims().z(), (bk + 1) * B); ++k)
          for (int j = bj * B; j < std::min(g.dims().y(), (bj + 1) * B); ++j)
            for (int i = bi * B; i < std::min(g.dims().x(), (bi + 1) * B); ++i)
              g.set(i, j, k, float(g.position(i, j, k).z() - h));
      }
  }
}

/// Soil volume [m^3]: vertexVolume summed over every vertex (independent of totalVolume()).
inline double sumVolume(const SparseGrid& g, VolumeEstimator e) {
  double v = 0.0;
  for (int k = 0; k < g.dims().z(); ++k)
    for (int j = 0; j < g.dims().y(); ++j)
      for (int i = 0; i < g.dims().x(); ++i) v += vertexVolume(g.get(i, j, k), g.dx(), e);
  return v;
}

using Poly = Polygon2;  ///< polygon in the (x, z) plane, counter-clockwise (core/polygon2d.h)

/// Cross-section of a plate (length, thickness) in the plane of its normal n = (nx, nz) and
/// up axis (-nz, nx), origin at the edge point (x0, z0): local (y, z) in [0, len] x [-t, 0].
inline Poly plateSection(double x0, double z0, const Vec2& n, double len, double t) {
  return terracut::plateSection(Vec2(x0, z0), n, len, t);
}
using terracut::clipBelow;
using terracut::convexHull;
inline double area(const Poly& p) { return polygonArea(p); }
inline double perimeter(const Poly& p) { return polygonPerimeter(p); }

/// The cross-section swept by a plate translated by L along +x through ground z <= h
/// (Minkowski sum of a convex section and a segment = hull of its two end copies).
inline Poly sweptSection(double x0, double z0, const Vec2& n, double len, double t, double L, double h) {
  Poly a = clipBelow(plateSection(x0, z0, n, len, t), h);
  Poly b = clipBelow(plateSection(x0 + L, z0, n, len, t), h);
  a.insert(a.end(), b.begin(), b.end());
  return convexHull(a);
}

}  // namespace terracut::testing
