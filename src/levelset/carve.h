// Carving the tool out of the soil: CSG difference f_s <- max(f_s, -f_t) (paper Eq. 6) over
// the vertices near the tool, with the removed volume per vertex (from Eq. 4 or the centred
// estimator) and the tool-surface samples s_t of the vertices that lost soil (docs/model.md section 2,
// steps 2-4).
#pragma once

#include <limits>
#include <vector>

#include "core/types.h"
#include "levelset/sparse_grid.h"
#include "levelset/tool_shape.h"
#include "levelset/volume.h"

namespace terracut {

class Lanes;  // core/lanes.h

/// One vertex that lost soil in a step.
struct RemovedSample {
  Vec3i vertex;        ///< grid indices
  /// The vertex's grid value after the carve (its CSG, then its re-distancing) [m]: what
  /// grid.get(vertex) returns until the grid changes again. Kept here (it fills the padding
  /// before `position`) so that the cutting model's refit need not read the grid, whose lines
  /// the carve has just written on another core (docs/performance.md).
  float value = 0.0f;
  Vec3 position;       ///< world position of the vertex [m]
  Vec3 tool_point;     ///< s_t, world [m]: the tool surface point closest to the vertex at the sub-step that changed it, at the step's end pose
  double volume;       ///< dV = V(f_old) - V(f_new) > 0 [m^3]
};

struct CarveOptions {
  VolumeEstimator estimator = VolumeEstimator::Centered;
  /// Largest displacement of any tool point between two sub-steps, as a fraction of dx.
  /// Sub-stepping carves the swept volume, so the removed volume does not depend on dt.
  double max_substep_fraction = 0.25;
  /// Re-distance air vertices inside the swept region so that f stays a true distance near
  /// the new surface (needed by the centred estimator for tools thinner than dx).
  bool redistance = true;
  /// The previous carve ended at `from` (the step loop after its first step): the start pose
  /// is then already carved (f_s >= -f_t there), so only the sub-steps u = 1/n..1 are
  /// evaluated: one pose fewer per vertex (half the tool SDF work at one sub-step per step).
  /// Leave false for a path whose start was never carved.
  bool start_carved = false;
  /// Carve in two lanes of block columns (core/lanes.h; null, or one thread: one lane on the
  /// caller), each lane carving, re-distancing and sampling its own blocks. The grid and the
  /// result do not depend on it, nor on the split below (carve.cpp). Not from inside a lane of
  /// the same Lanes (run() is not re-entrant).
  Lanes* lanes = nullptr;
  /// Where the lanes should meet: a plane through split_point [m] with normal split_normal,
  /// lane 0 on its negative side (the step loop passes the slope march's split of its last
  /// step, so that each core carves what its own half march then reads). Not finite (the
  /// default): the middle of the swept region's columns. Speed only.
  Vec3 split_point = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  Vec3 split_normal = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
};

struct CarveResult {
  double removed_volume = 0.0;          ///< total dV this step [m^3]
  std::vector<RemovedSample> removed;   ///< vertices with dV > 0, in a deterministic order
  int substeps = 0;                     ///< sub-steps used
  long vertices_visited = 0;            ///< vertices whose tool SDF was evaluated
  long vertices_changed = 0;            ///< vertices whose f_s value changed
};

/// Carve the tool moving from pose `from` to pose `to` in this step out of the grid.
CarveResult carve(SparseGrid& grid, const ToolShape& tool, const Pose& from, const Pose& to,
                  const CarveOptions& options);
/// The same into `out`, whose removed list keeps its storage from call to call: a step loop
/// that passes the same result then allocates nothing for it once it is large enough
/// (a fresh list is fresh memory, and each new page faults: docs/performance.md).
void carve(SparseGrid& grid, const ToolShape& tool, const Pose& from, const Pose& to, const CarveOptions& options,
           CarveResult& out);

/// Least-squares plane through the tool points P_t of a carve result (docs/model.md section 2, step 4).
struct ToolPlaneFit {
  bool valid = false;        ///< false with fewer than 3 points or a degenerate spread
  Vec3 point = Vec3::Zero();   ///< p_t, centroid of P_t [m]
  Vec3 normal = Vec3::Zero();  ///< n_t, oriented like `reference_normal`
  Vec3 width_axis = Vec3::Zero();  ///< w = normalize(n_t x g); falls back to reference_width when n_t || g
  double width_min = 0.0;    ///< extent of P_t along w, relative to p_t [m]
  double width_max = 0.0;
  int count = 0;
};
ToolPlaneFit fitToolPlane(const std::vector<RemovedSample>& removed, const Vec3& gravity,
                          const Vec3& reference_normal, const Vec3& reference_width);

}  // namespace terracut
