// Small fixtures for the particle tests: a flat soil grid filled by hand (so these tests do
// not depend on the terrain module) and its chunked mesh.
#pragma once

#include <algorithm>
#include <memory>

#include "cutting/cutting_model.h"
#include "levelset/sparse_grid.h"
#include "mesh/chunked_mesher.h"

namespace terracut::test {

/// Soil below z = height: f = clamp(z - height, -dx, dx) at every vertex.
inline std::unique_ptr<SparseGrid> flatGrid(const Vec3& min, const Vec3& max, double dx, double height) {
  auto g = std::make_unique<SparseGrid>(min, max, dx);
  const Vec3i d = g->dims();
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) {
        const double f = std::clamp(g->position(i, j, k).z() - height, -dx, dx);
        g->set(i, j, k, float(f));
      }
  return g;
}

/// An active slice whose wedge surface segment runs from a to b.
inline SliceRecord sliceAlong(int index, const Vec3& a, const Vec3& b) {
  SliceRecord s;
  s.index = index;
  s.active = true;
  s.line_a = a;
  s.line_b = b;
  s.centre = a;
  s.h_axis = (b - a).normalized();
  s.u_axis = Vec3(0, 0, 1);
  s.depth = 0.1;
  return s;
}

}  // namespace terracut::test
