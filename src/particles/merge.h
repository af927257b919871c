// Merging a resting particle back into the level set (docs/model.md section 6: "merges back into the
// level set (CSG union)"), conserving volume as the grid's own estimator measures it.
//
// The soil is united with a sphere centred at the particle, f <- min(f, |p - c| - R), whose
// radius R is solved so that the estimator's soil volume (Eq. 4 or the centred cell
// fraction, levelset/volume.h) grows by exactly the particle's volume. The added volume is a
// continuous, non-decreasing, piecewise-linear function of R for both estimators, so a
// bisection on R brackets it to the last bit; the remaining error is the float storage of
// the grid (one ulp of f is ~1e-9 dx), which one final correction of the changed vertex with
// the smallest |f| (the finest float spacing, inside the estimator's linear range) reduces
// to about 1e-11 of the volume. What still remains is reported as `residual` so that the
// caller can carry it in its budget instead of losing it.
#pragma once

#include "core/types.h"
#include "levelset/sparse_grid.h"
#include "levelset/volume.h"

namespace terracut {

struct MergeResult {
  bool merged = false;      ///< false: the grid could not take the volume (nothing changed)
  double target = 0.0;      ///< volume asked for [m^3]
  double added = 0.0;       ///< estimator volume actually added, sum of V(f_new) - V(f_old) [m^3]
  double residual = 0.0;    ///< target - added (float round-off, ~1e-11 relative) [m^3]
  double radius = 0.0;      ///< radius R of the united sphere [m]
  int vertices_changed = 0; ///< grid vertices written
};

/// Unite the soil with a sphere at `centre` [m] holding `volume` [m^3] of soil by estimator
/// `estimator`. The radius is searched in (0, max_radius] [m]; when even max_radius cannot
/// add the volume (the sphere leaves the grid, or lies inside soil already) nothing is
/// written and merged = false. Writes through grid.set (block versions are bumped).
/// Throws Error for a non-positive volume or max_radius.
MergeResult mergeSphereVolume(SparseGrid& grid, VolumeEstimator estimator, const Vec3& centre,
                              double volume, double max_radius);

}  // namespace terracut
