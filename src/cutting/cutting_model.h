// The paper's discretised 3D model ("Discretisation of the Model", "Terrain Slope
// Estimation"; docs/model.md section 2 steps 4-7): from one step's carve result to per-slice 2D
// wedges, the FEE force of each (cutting/fee.h), and the total force and moment on the tool.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <vector>

#include "core/lanes.h"
#include "core/types.h"
#include "cutting/cutting_config.h"
#include "cutting/fee.h"
#include "cutting/slope_estimation.h"
#include "levelset/carve.h"
#include "levelset/sparse_grid.h"
#include "levelset/tool_shape.h"

namespace terracut {

/// One slice's wedge and force (docs/model.md sections 3, 5, 9).
struct SliceRecord {
  int index = 0;                 ///< stable slice index: floor(s / w_s), s along w from the tool origin
  Vec3 centre = Vec3::Zero();    ///< centre of the slice on the tool line, world [m]
  Vec3 h_axis = Vec3::Zero();    ///< slice frame: horizontal, from the tool into the soil
  Vec3 u_axis = Vec3::Zero();    ///< slice frame: up (against gravity)
  /// The slicing frame's w = u x h (SlicingFrame::width_axis), normalised; zero when the
  /// axes are unset.
  Vec3 widthAxis() const {
    const Vec3 w = u_axis.cross(h_axis);
    return w.norm() > 0.5 ? Vec3(w.normalized()) : Vec3(Vec3::Zero());
  }
  double alpha = 0.0;            ///< slope inclination [rad]
  double rho = 0.0;              ///< tool/soil angle [rad]
  double depth = 0.0;            ///< d, perpendicular to the slope line [m]
  double submerged_length = 0.0; ///< length of the tool below the slope line [m]
  double beta = 0.0;             ///< failure angle [rad]
  double delta_eff = 0.0;        ///< delta' [rad]
  double Q = 0.0;                ///< surcharge per width the wedge carries, Q(beta) [N/m]
  double v_bw = 0.0;             ///< v_bw . i_b of Eq. 3 [m/s] (a dynamic tool: of the attempted motion)
  Vec3 velocity = Vec3::Zero();  ///< slice velocity projected on the slicing plane [m/s]
  Vec3 force = Vec3::Zero();     ///< force on the tool from this slice [N]
  /// where the slice force acts: tip + FeeResult::lever_fraction of the submerged segment
  /// (weight term at 1/3, uniform terms at 1/2; docs/wedge_physics.md) [m]
  Vec3 application_point = Vec3::Zero();
  Vec3 wedge_velocity = Vec3::Zero();  ///< v_w = a i_w of Eq. 3's decomposition, world [m/s]
  double normal = 0.0;           ///< w_s F cos delta' [N]
  double tangential = 0.0;       ///< force . i_b [N]
  Vec3 line_a = Vec3::Zero();    ///< slope-line segment drawn as the white line: from the
  Vec3 line_b = Vec3::Zero();    ///< tool along L, length wedge_length [m]
  double wedge_length = 0.0;     ///< l = d (cot rho + cot footprint_beta), bounded (cutting_model.cpp) [m]
  double footprint_beta = 0.0;   ///< beta of the footprint: beta, or the last regular beta / Rankine [rad]
  double window_march = 0.0;     ///< slope window: march reach from the tool plane [m]
  double window_decay = 0.0;     ///< slope window: weight decay length [m]
  bool beta_at_bound = false;    ///< beta at an end of its interval (footprint from footprint_beta)
  bool alpha_clamped = false;    ///< alpha clamped at +-alpha_max
  int samples = 0;               ///< terrain surface samples used for L
  double width = 0.0;            ///< width the force uses: w_s clipped to the submerged width [m]
  /// centre of that clipped strip relative to the slice's mid-plane, along w [m] (0 but for
  /// an edge slice); the surcharge footprint is the clipped strip (particles/surcharge.h)
  double strip_offset = 0.0;
  Vec3 tip = Vec3::Zero();       ///< tool tip in the slice (lowest P_t on the tool line) [m]
  double alpha_raw = 0.0;        ///< slope inclination before the +-alpha_max clamp [rad]
  bool parallel = false;         ///< L (nearly) parallel to the tool line: nearest-sample fallback
  bool probed = false;           ///< buried tool: L from the surface probed above the tool
  bool active = false;           ///< d > 0: the slice cuts
  bool singular = false;         ///< the FEE cap was used
  bool clamped_negative = false; ///< negative FEE force clamped to 0
};

/// Totals of one step (the `fee` block of forces.json).
struct CuttingResult {
  Vec3 force = Vec3::Zero();     ///< sum of slice forces on the tool [N]
  Vec3 torque = Vec3::Zero();    ///< about the tool origin [N m]
  double normal = 0.0;           ///< sum of slice normals [N]
  double tangential = 0.0;       ///< sum of slice tangentials [N]
  double depth_mean = 0.0;       ///< over active slices [m]
  double rho_mean = 0.0;         ///< [rad]
  double alpha_mean = 0.0;       ///< [rad]
  double delta_eff_mean = 0.0;   ///< [rad]
  int slices_active = 0;
  int slices_singular = 0;
  ToolPlaneFit plane;
  Vec3 plane_point = Vec3::Zero();   ///< tool plane used for slicing (after refineToolPlane) [m]
  Vec3 plane_normal = Vec3::Zero();  ///< its front normal n_t
  Vec3 width_axis = Vec3::Zero();  ///< w used for slicing (slicing.h)
  bool width_fallback = false;     ///< w from the pose: tool normal nearly parallel to gravity
  long cells_evaluated = 0;        ///< slope estimation: cells examined this step (read or taken from the cell cache)
  std::vector<SliceRecord> slices;  ///< ordered by index
  double ms_overlap = 0.0, ms_slope = 0.0, ms_fee = 0.0;  ///< wall time of the phases [ms] (timings only)
};

/// Per-step inputs besides the grid and carve result.
struct CuttingStepInput {
  Pose pose;                       ///< tool pose at the end of the step
  Vec3 velocity = Vec3::Zero();    ///< tool origin velocity [m/s]
  Vec3 angular_velocity = Vec3::Zero();  ///< [rad/s]
  Vec3 gravity = Vec3(0, 0, -9.81);      ///< [m/s^2]
  const std::map<int, double>* surcharge = nullptr;  ///< Q per slice index [N/m], from particles
  /// Load lying on each slice's slope line, per slice index (Q(beta) inside the
  /// minimisation, docs/wedge_physics.md); used instead of `surcharge` for an index it has.
  const std::map<int, SurchargeProfile>* surcharge_profile = nullptr;
  /// Gate each slice's passive force on its approach speed (gateOnApproach, issue 12). Off
  /// for a dynamic tool: at rest it must still meet the full resistance, and its failure
  /// constraint already lets it retreat freely (sim/dynamic_tool.h).
  bool gate_approach = true;
  /// A dynamic tool (issue 12 item 5, docs/wedge_physics.md "A dynamic tool at rest"): the
  /// motion it attempts in the next step, v* = v + dt (drive / m + g) of its origin [m/s] and
  /// w* [rad/s] (DynamicTool::attemptedVelocity). When set, Eq. 3 and its decomposition use
  /// each slice's attempted velocity raised to at least incipientSpeed(c1) along its
  /// direction (incipientVelocity) instead of `velocity`; `velocity` still gives
  /// SliceRecord::velocity and the wedge's (spawn) velocity.
  bool attempted = false;
  Vec3 attempted_velocity = Vec3::Zero();          ///< [m/s]
  Vec3 attempted_angular_velocity = Vec3::Zero();  ///< [rad/s]
};

/// Keeps what must persist between steps (each slice's previous beta).
/// The split of a frame's slices between the two half marches of the slope phase
/// (docs/performance.md "Threads"): `cost[q]` is slice index_min + q's share of the march
/// (cutting_model.cpp: the samples of its previous step's line). Returns the first
/// slice of the second half, k in [index_min, index_min + n - 1]: the one in
/// index_min + 1 .. index_min + n - 1 whose two halves' cost sums differ least (ties: the
/// middle, index_min + n / 2, then the lowest k), except that `previous` (the last step's
/// split) is kept while it lies in that range and its imbalance exceeds the best one by at
/// most `keep` of the total. n = 1 gives index_min (the second half takes the slice).
inline constexpr double kSplitKeep = 0.1;  ///< [-] of the total cost
/// The keep fraction of the slope phase's split by samples (splitIndex): with a tenth the
/// dome's split stayed where its halves' samples differed by a tenth.
inline constexpr double kSampleSplitKeep = 0.05;
int balancedSplit(const std::vector<double>& cost, int index_min, int previous, double keep = kSplitKeep);

/// A value per slice index, for the per-step histories of CuttingModel (a step's slices are a
/// contiguous range of indices, and the range moves little from step to step): a flat array
/// over the range of indices set so far, instead of a tree of nodes (a std::map cost an
/// allocation per slice and step, on the caller, between the two lanes' parts).
template <class T>
class SliceTable {
 public:
  /// The value of slice k, or null when none is set.
  const T* find(int k) const {
    const long i = long(k) - long(first_);
    return i >= 0 && i < long(values_.size()) && set_[size_t(i)] ? &values_[size_t(i)] : nullptr;
  }
  void set(int k, const T& value) {
    if (values_.empty()) {
      first_ = k;
    } else if (k < first_) {
      const size_t grow = size_t(long(first_) - long(k));
      values_.insert(values_.begin(), grow, T{});
      set_.insert(set_.begin(), grow, uint8_t(0));
      first_ = k;
    }
    const size_t i = size_t(long(k) - long(first_));
    if (i >= values_.size()) {
      values_.resize(i + 1, T{});
      set_.resize(i + 1, uint8_t(0));
    }
    values_[i] = value;
    set_[i] = 1;
  }
  /// Forget every value (the storage stays).
  void clear() { std::fill(set_.begin(), set_.end(), uint8_t(0)); }

 private:
  int first_ = 0;           ///< slice index of values_[0]
  std::vector<T> values_;
  std::vector<uint8_t> set_;  ///< 1 where values_ holds a value
};

class CuttingModel {
 public:
  CuttingModel(const SoilParams& soil, const CuttingConfig& config, const ToolShape& tool);
  /// Run the step's parallel parts on `lanes` (core/lanes.h; null: one thread). The results
  /// are the same for 1 and 2 threads: the split into lanes is fixed.
  void setLanes(Lanes* lanes) { lanes_ = lanes; }
  CuttingResult evaluate(const SparseGrid& grid, const CarveResult& carve,
                         const CuttingStepInput& input);
  /// The plane between the slope march's two lanes in the last step: a point on it [m] and
  /// its normal, the width axis w (lane 0's slices on its negative side). False before a step
  /// with slices. The step loop carves in two lanes split near it (CarveOptions::split_point).
  bool laneBoundary(Vec3& point, Vec3& normal) const {
    if (!has_boundary_) return false;
    point = boundary_point_;
    normal = boundary_normal_;
    return true;
  }

 private:
  struct StepSlices;  // the step's slicing frame and per-slice tool points (cutting_model.cpp)
  StepSlices overlapPhase(const SparseGrid& grid, const CarveResult& carve, const CuttingStepInput& input,
                          CuttingResult& res) const;
  void toolPointsPhase(const SparseGrid& grid, const CuttingStepInput& input, StepSlices& st,
                       CuttingResult& res) const;
  std::vector<SliceWindow> sliceWindows(const StepSlices& st, double dx) const;
  /// Each slice's march and decay (the wedge window or the fixed one): sliceWindows without the
  /// face floors.
  std::vector<SliceWindow> reachWindows(const StepSlices& st, double dx) const;
  void slopePhase(const SparseGrid& grid, const CarveResult& carve, StepSlices& st, CuttingResult& res);
  int splitIndex(const StepSlices& st, double dx);  ///< first slice of the second half march
  void feePhase(const CuttingStepInput& input, const StepSlices& st, CuttingResult& res);
  void footprint(const StepSlices& st, const FeeResult& fr, int q, SliceRecord& rec);
  /// snapWidthToTool with the tool's sides walked from the P_t extent's ends
  void snapToToolSides(SlicingFrame& frame, const Pose& pose, const SparseGrid& grid,
                       const std::vector<RemovedSample>& removed) const;

  SoilParams soil_;
  CuttingConfig config_;
  const ToolShape* tool_;
  SliceTable<double> previous_beta_;  ///< [rad] per slice index
  /// The slice's previous wedge, as its next slope window reads it (reachWindows, footprint).
  struct PreviousWedge {
    double reach = 0.0;       ///< wedge reach l sin rho [m] (the window's march)
    double base_angle = 0.0;  ///< rho + beta of that wedge [rad] (its base, SliceWindow)
  };
  SliceTable<PreviousWedge> previous_wedge_;
  SliceTable<double> previous_rho_;   ///< rho of the slice's previous step [rad] (the seeds' floor, faceFloor)
  SliceTable<int> previous_samples_;  ///< samples of the slice's line in its previous step (the lanes' split)
  SliceTable<double> regular_beta_;   ///< last beta strictly inside its interval [rad] per slice index (footprints)
  /// One per lane, each marching one half of the frame's slices; reused between steps: each
  /// keeps its allocations and the grid-derived cell cache (results do not depend on it).
  std::array<SlopeEstimator, 2> estimators_;
  Lanes* lanes_ = nullptr;
  int previous_split_ = std::numeric_limits<int>::min();  ///< splitIndex() of the last step (min: none)
  bool has_boundary_ = false;            ///< laneBoundary()
  Vec3 boundary_point_ = Vec3::Zero();   ///< [m]
  Vec3 boundary_normal_ = Vec3::Zero();
  mutable Lanes serial_;                 ///< lanes() when none is set: both lanes on the caller
  Lanes& lanes() const { return lanes_ ? *lanes_ : serial_; }
 public:
  /// Forget the per-slice history (a new run).
  void reset() {
    previous_beta_.clear();
    previous_wedge_.clear();
    previous_rho_.clear();
    previous_samples_.clear();
    regular_beta_.clear();
    previous_split_ = std::numeric_limits<int>::min();
    has_boundary_ = false;
  }
};

}  // namespace terracut
