// Terrain slope estimation per slice (paper, "Terrain Slope Estimation" and Figure 2-a-bottom;
// SPEC section 2 step 6 and section 3).
//
// 1. Seeds: the surface cells (corner signs differ, marching-cubes mask not 0/255) among the
//    8 cells around every vertex that lost volume this step (CarveResult::removed).
// 2. March: breadth-first from the seeds to the cells sharing a sign-changing edge (the paper:
//    "the vertices incident to such an edge have a negative and a positive signed distance
//    value"), in a fixed neighbour order, while the cell stays
//      - in the slice: |s(centre) - s_mid| < w_s/2 + dx/2 (a cell half-way into the strip
//        still belongs to it, and a strip narrower than a cell still sees one column),
//      - in front of the tool plane: the cell reaches into the front half-space, i.e. its
//        centre's distance exceeds -0.5 dx |n_t|_1 (the cells the tool plane cuts are kept:
//        the carved face joins the seeds to the ground through cells that straddle it), and
//      - within cutting.slope_march of it: distance <= slope_march, and
//      - inside the grid (all corners are grid vertices: the grid's sides, which read as air
//        outside, are not terrain).
// 3. One sample per visited cell: the mean of its marching-cubes triangle centroids
//    (polygonizeCell, the mesher's own tables), taken only from cells clear of the tool: the
//    centre's distance to the tool plane exceeds dx (0.5 |n_t|_1 + 1). The first term keeps
//    out every cell the plane cuts (the carved tool face); the second every cell with a corner
//    in the band the carve rewrote (|f_t| < dx), whose crossings are rounded towards the tool.
//    Cells nearer than that are still marched through (they connect the seeds to the ground).
// 4. Fit: weighted total least squares (weighted PCA) in the slice's (h, u) coordinates,
//    weights exp(-distance to the tool plane / cutting.slope_decay), so vertical faces work.
//    The line is oriented by the samples' SDF gradients: its up normal points to the air side,
//    so a vertical face with soil in +h has alpha = +90 deg.
// 5. Intersection with the tool line (the tool plane in the slice), see intersectToolLine.
//
// Degenerate cases (never NaN): no sample: the slice is inactive; one sample: a horizontal
// line through it (alpha = 0); equal spread in every direction: the horizontal axis is taken
// (atan2(0, 0) = 0); a line within parallel_min of the tool line: the intersection is the
// projection on the tool line of the sample nearest to the tool; |alpha| > alpha_max:
// clamped, L turned about its intersection with the tool line (submerged length kept).
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.h"
#include "cutting/slicing.h"
#include "levelset/carve.h"
#include "levelset/sparse_grid.h"

namespace terracut {

struct SlopeOptions {
  double decay = 0.5;         ///< cutting.slope_decay: weight exp(-distance / decay) [m]
  double march = 3.0;         ///< cutting.slope_march: farthest cell from the tool plane [m]
  double alpha_max = 1.3962634;   ///< |alpha| clamp [rad] (80 deg): keeps the wedge on the +h side
  double parallel_min = 0.0349066;  ///< L closer than this to the tool line counts as parallel [rad] (2 deg)
};

/// One terrain surface sample (one marching-cubes cell).
struct SurfaceSample {
  Vec3 position = Vec3::Zero();  ///< mean of the cell's triangle centroids [m]
  Vec3 normal = Vec3::Zero();    ///< unit SDF gradient of the cell (towards the air)
  double distance = 0.0;         ///< to the tool plane, front side positive [m]
};

/// Weighted sums of 2D samples for the line fit (single pass).
struct LineAccumulator {
  double w = 0.0, wx = 0.0, wy = 0.0, wxx = 0.0, wxy = 0.0, wyy = 0.0;
  Vec2 wn = Vec2::Zero();        ///< weighted sum of the sample normals
  double best_weight = -1.0;     ///< largest weight seen
  Vec2 best = Vec2::Zero();      ///< the sample with the largest weight (nearest the tool)
  int count = 0;
  void add(const Vec2& p, const Vec2& normal, double weight);
};

/// The slope line L of one slice in (h, u) coordinates.
struct SlopeLine {
  int samples = 0;                    ///< 0: no line
  Vec2 point = Vec2::Zero();          ///< weighted centroid [m]
  Vec2 direction = Vec2::UnitX();     ///< e_L: unit, soil on its right (up normal (-e.y, e.x) to the air)
  double alpha = 0.0;                 ///< atan2(e.y, e.x), unclamped [rad]
  Vec2 nearest = Vec2::Zero();        ///< sample nearest the tool [m]
  double weight_sum = 0.0;
};
SlopeLine fitSlopeLine(const LineAccumulator& acc);

/// The slice's wedge geometry (SPEC section 3).
struct SliceGeometry {
  bool active = false;             ///< d > 0 and the tool rises out of the soil (b . n_L > 0)
  double alpha = 0.0;              ///< clamped inclination [rad]
  double alpha_raw = 0.0;          ///< before the clamp [rad]
  double rho = 0.0;                ///< angle from the tool ray (intersection -> tip) to L [rad]
  double depth = 0.0;              ///< d = submerged_length sin(rho), perpendicular to L [m]
  double submerged_length = 0.0;   ///< intersection -> tip along the tool line [m]
  double contact_length = 0.0;     ///< tool length in soil: min(intersection, top of P_t) - tip [m]
  Vec2 intersection = Vec2::Zero();  ///< L x tool line, (h, u) [m]
  Vec2 tip = Vec2::Zero();           ///< the lowest P_t on the tool line [m]
  Vec2 contact_top = Vec2::Zero();   ///< upper end of the tool part in soil [m]
  Vec2 slope_dir = Vec2::UnitX();    ///< direction of the (clamped) L into +h
  bool parallel = false;           ///< the parallel fallback was used
  bool clamped = false;            ///< alpha was clamped
};

/// Intersect L with the tool line {tool_point + t tool_up}; the tip is at t = tip_t and the
/// highest P_t at t = top_t. The tool is fully buried (contact_top below the intersection)
/// only when top_t lies more than 2 dx below L (perpendicular to L), so P_t stopping a cell
/// short of the surface does not count as burial.
SliceGeometry intersectToolLine(const SlopeLine& line, const Vec2& tool_point, const Vec2& tool_up,
                                double tip_t, double top_t, double dx, const SlopeOptions& options);

/// A buried tool (paper's march finds no surface connected to the tool): walk up from `from`
/// along `up` in steps of dx/2 (trilinear SDF) for at most `max_distance` [m]; returns true and
/// the first zero crossing in *hit when `from` is in soil and the walk reaches air. The slice
/// then uses a horizontal line through *hit (documented in cutting_model.cpp).
bool probeSurfaceAbove(const SparseGrid& grid, const Vec3& from, const Vec3& up, double max_distance,
                       Vec3* hit);
/// Trilinear interpolation of the grid values at a world point [m].
double gridValueTrilinear(const SparseGrid& grid, const Vec3& p);

/// Seeds and marches the surface for every slice of one step, sharing the cell data (corner
/// signs, sample) between slices: no cell is polygonised twice.
class SlopeEstimator {
 public:
  SlopeEstimator() = default;
  SlopeEstimator(const SparseGrid& grid, const SlicingFrame& frame, const SlopeOptions& options) {
    begin(grid, frame, options);
  }
  /// Start a new step (drops every cell and sample but keeps the memory: a fresh allocation per
  /// step costs more in page faults than the march itself). `grid` and `frame` must outlive
  /// the step's estimate() calls.
  void begin(const SparseGrid& grid, const SlicingFrame& frame, const SlopeOptions& options);

  /// Collect the seed cells around the vertices of `removed` (call once per step).
  void seed(const std::vector<RemovedSample>& removed);
  /// March slice `index` and fit its line. The visited sample ids are appended to
  /// `sample_ids` when non-null (see sample()).
  SlopeLine estimate(int index, std::vector<int>* sample_ids = nullptr);

  const SurfaceSample& sample(int id) const { return samples_[size_t(id)]; }
  long cellsEvaluated() const { return long(cells_.size()); }  ///< cells whose corners were read
  long samplesComputed() const { return long(samples_.size()); }
  size_t seedCount() const { return seeds_.size(); }

 private:
  struct Cell {
    Vec3i corner;          ///< vertex indices of corner 0
    double s = 0.0;        ///< centre along w [m]
    double distance = 0.0; ///< centre to the tool plane [m]
    uint16_t edges = 0;    ///< sign-changing edges (bit axis*4 + o1 + 2*o2)
    bool surface = false;  ///< mask not 0/255
    bool marchable = false;///< surface, in front, within the march distance
    bool sampleable = false;  ///< marchable and clear of the tool
    int sample = -1;       ///< index into samples_, computed on first use
    int visit = -1;        ///< last estimate() call that visited it
  };
  int cellId(int i, int j, int k);  ///< creates the cell on first use; -1 outside the grid
  int sampleOf(int cell_id);
  bool inWindow(int index, double s) const;

  const SparseGrid* grid_ = nullptr;
  const SlicingFrame* frame_ = nullptr;
  SlopeOptions options_;
  double half_window_ = 0.0;     ///< w_s/2 + dx/2 [m]
  double march_margin_ = 0.0;    ///< 0.5 dx |n_t|_1: a cell whose centre is closer to the plane is cut by it [m]
  double sample_margin_ = 0.0;   ///< march_margin_ + dx [m]
  std::vector<char> is_seed_;
  // Cell key -> index into cells_: open addressing with linear probing (the march does ~10
  // lookups per visited cell; std::unordered_map made them 80 % of the step).
  std::vector<int64_t> keys_;  ///< -1: empty slot
  std::vector<int32_t> slots_;
  size_t mask_ = 0;
  void grow();
  std::vector<Cell> cells_;
  std::vector<SurfaceSample> samples_;
  std::vector<int> seeds_;  ///< marchable seed cells, first-seen order
  std::vector<int> queue_;
  int visit_counter_ = 0;
};

}  // namespace terracut
