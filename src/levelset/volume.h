// Soil volume carried by a grid vertex, from its signed distance value.
#pragma once

#include "levelset/grid_config.h"
#include "levelset/sparse_grid.h"

namespace terracut {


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
