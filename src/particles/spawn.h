// Where a particle is spawned (docs/model.md section 6; paper Figure 2-b-C: removed volume "is
// deposited on top of the failing soil wedge in the form of particles"): candidate centres
// above a slice's wedge surface segment line_a..line_b, nearest the tool first, and the free
// space tests against the soil level set. The tool and the other particles are tested by
// ParticleSystem, which knows them.
#pragma once

#include <vector>

#include "core/types.h"
#include "cutting/cutting_model.h"
#include "levelset/sparse_grid.h"

namespace terracut {

/// Candidate centres [m] for a particle of `radius` [m] over an active slice's wedge, in the
/// order to try them: layer by layer (layer k's centres sit (radius + gap) + k (2 radius +
/// gap) above L, along L's upward normal in the slicing plane), and within a layer from the
/// tool outwards in steps of `radius` along L, over the segment's length (at least
/// 2 radius, so a shallow wedge still gets a spot near the tool). Empty for an inactive
/// slice or a degenerate segment. up: unit vector against gravity. At most
/// kMaxSpawnCandidates (the first ones in that order): a radius of 1e-9 m asked for 5e8
/// spots per slice and step, 12.6 GB before the run failed (docs/hostile_input.md).
inline constexpr size_t kMaxSpawnCandidates = 100000;
std::vector<Vec3> spawnCandidates(const SliceRecord& slice, double radius, double gap,
                                  int layers, const Vec3& up);

/// Trilinear interpolation of the grid's signed distance at a world point [m] (air, +dx,
/// outside the grid).
double sampleGrid(const SparseGrid& grid, const Vec3& p);

/// True when a sphere at `centre` of `radius` [m] looks clear of soil: the interpolated
/// level set is positive (air) at the centre and at the six points `radius` away along the
/// world axes. The band is clamped to dx, so this is a sign test, exact at those points.
bool clearOfSoil(const SparseGrid& grid, const Vec3& centre, double radius);

}  // namespace terracut
