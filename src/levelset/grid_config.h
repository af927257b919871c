// Configuration of the level set grid (keys grid.*, docs/scene_keys.md).
#pragma once

#include "core/types.h"

namespace terracut {

enum class VolumeEstimator {
  Paper,     ///< Eq. 4: V = -f/dx * dx^3 for f < 0, else 0 (under-counts ~dx/2 per unit area)
  Centered,  ///< cell fraction V = clamp(1/2 - f/dx, 0, 1) * dx^3 (unbiased for a plane)
};

struct GridConfig {
  double dx = 0.05;                    ///< grid spacing [m]
  Vec3 min = Vec3(-2, -4, -2);         ///< lower corner [m]
  Vec3 max = Vec3(8, 4, 1);            ///< upper corner [m]
  VolumeEstimator volume = VolumeEstimator::Centered;
};

}  // namespace terracut
