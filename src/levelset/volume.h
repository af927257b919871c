// Soil volume carried by a grid vertex, from its signed distance value.
#pragma once

#include "levelset/sparse_grid.h"

namespace terracut {

enum class VolumeEstimator {
  Paper,     ///< Eq. 4: V = -f/dx * dx^3 for f < 0, else 0 (under-counts ~dx/2 per unit area)
  Centered,  ///< cell fraction V = clamp(1/2 - f/dx, 0, 1) * dx^3 (unbiased for a plane)
};

/// Volume [m^3] associated with a vertex whose signed distance is f [m] on a grid of spacing dx [m].
inline double vertexVolume(double f, double dx, VolumeEstimator e) {
  double frac;
  if (e == VolumeEstimator::Paper) {
    frac = f < 0.0 ? -f / dx : 0.0;
  } else {
    frac = 0.5 - f / dx;
  }
  frac = frac < 0.0 ? 0.0 : (frac > 1.0 ? 1.0 : frac);
  return frac * dx * dx * dx;
}

/// Total soil volume [m^3] of the grid (uniform soil blocks count kBlockVolume * dx^3).
double totalVolume(const SparseGrid& grid, VolumeEstimator e);

}  // namespace terracut
