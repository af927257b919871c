// Terrain slope estimation per slice (paper, "Terrain Slope Estimation" and Figure 2-a-bottom;
// docs/model.md section 2 step 6 and section 3).
//
// 1. Seeds: the surface cells (corner signs differ, marching-cubes mask not 0/255) among the
//    8 cells around every vertex that lost volume this step (CarveResult::removed); in the
//    slope phase only those of the carved face down to a cell below each slice's highest P_t
//    (SliceWindow::face_floor, faceFloor: the face's top, where it meets the ground).
// 2. March: breadth-first from the seeds to the cells sharing a sign-changing edge (the paper:
//    "the vertices incident to such an edge have a negative and a positive signed distance
//    value"), in a fixed neighbour order (through the face neighbours sharing such an edge,
//    which reaches the same cells with half the probes: NeighbourTable in the .cpp), while the
//    cell stays
//      - in the slice: |s(centre) - s_mid| < w_s/2 + dx/2 - 1e-9 dx (a cell half-way into the
//        strip still belongs to it, and a strip narrower than a cell still sees one column; a
//        cell that only touches the slice's width with a face, whose weight is 0, does not),
//      - in front of the tool plane: the cell reaches into the front half-space, i.e. its
//        centre's distance exceeds -0.5 dx |n_t|_1 (the cells the tool plane cuts are kept:
//        the carved face joins the seeds to the ground through cells that straddle it), and
//      - within the slice's window: distance <= window.march (SliceWindow: the wedge's own
//        reach plus a margin by default, cutting.slope_window; docs/slope_estimation.md),
//      - inside the grid (all corners are grid vertices: the grid's sides, which read as air
//        outside, are not terrain). The grid's boundary is unknown ground, not a face: the
//        march stops there and the line is fitted to the samples it has (docs/model.md
//        section 3; a test runs a blade into the grid's end).
// 3. One sample per visited cell: the mean of its edge crossings, the marching-cubes vertices
//    of the cell (cellSurfacePoint, the mesher's own tables; invariant under the grid's
//    symmetries, which the mean of the triangles' centroids was not: docs/slope_estimation.md
//    section 2, "The sample of a cell"), taken only from cells clear of the tool: the
//    centre's distance to the tool plane exceeds dx (0.5 |n_t|_1 + 1). The first term keeps
//    out every cell the plane cuts (the carved tool face); the second every cell with a corner
//    in the band the carve rewrote (|f_t| < dx), whose crossings are rounded towards the tool.
//    Cells nearer than that are still marched through (they connect the seeds to the ground),
//    but not down the tool line from a cell whose surface faces the tool (the carved face):
//    the march goes up the face to its lip and out onto the ground, not down the face, which
//    has no sample (docs/slope_estimation.md section 2, "The face below the lip").
//    A sampled cell that faces down by 30 deg or more below the horizontal (facingWeight 0:
//    the underside of an overhang or of a slab over a void) is a dead end: the march does not
//    go on through it (docs/slope_estimation.md section 4).
// 4. Fit: weighted total least squares (weighted PCA) in the slice's (h, u) coordinates,
//    weights exp(-distance to the tool plane / window.decay) times the edge factors
//    (edgeWeight) and facingWeight(normal . up), so vertical faces work. A sample below the
//    slice's wedge base (SliceWindow::base_c, by more than the fade) is left out of its sums.
//    The line is oriented by the samples' SDF gradients: its up normal points to the air side,
//    so a vertical face with soil in +h has alpha = +90 deg.
// 5. Intersection with the tool line (the tool plane in the slice), see intersectToolLine.
//
// Degenerate cases (never NaN): no sample: the slice is inactive; one sample, or samples that
// coincide in (h, u) (one column of cells, as before the grid's boundary): a horizontal line
// through it (alpha = 0); equal spread in every direction: the horizontal axis is taken
// (atan2(0, 0) = 0); a line within parallel_min of the tool line: the intersection is the
// projection on the tool line of the sample nearest to the tool; |alpha| > alpha_max:
// clamped, L turned about its intersection with the tool line (submerged length kept).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "core/types.h"
#include "cutting/slicing.h"
#include "levelset/carve.h"
#include "levelset/sparse_grid.h"

namespace terracut {

/// Weight factor of a surface sample whose unit normal has the component `up` along the
/// slice's up axis: 1 for a surface facing up or sideways (up >= 0), falling linearly to 0 at
/// up = -1/2 (facing 30 deg below the horizontal). The underside of an overhang or of a slab
/// over a void is not the free surface the wedge rises through.
inline double facingWeight(double up) { return up >= 0.0 ? 1.0 : std::max(0.0, 1.0 + 2.0 * up); }

/// The fixed window's march stops at this many decay lengths even when cutting.slope_march is
/// longer (fixedWindow()).
inline constexpr double kMarchDecayLengths = 6.0;

/// One slice's march window (docs/slope_estimation.md): the march keeps the surface cells whose
/// centre lies at most `march` in front of the tool plane, and a sample at distance s from the
/// plane weighs exp(-s / decay).
struct SliceWindow {
  double march = 3.0;  ///< farthest cell centre from the tool plane [m]
  double decay = 0.5;  ///< weight decay length [m]
  /// The weights fall linearly to 0 over the last `fade` of the march (cell centre distance
  /// from march - fade to march) [m]; 0: a hard end (the fixed window).
  double fade = 0.0;
  /// The seeds' floor on the tool face [m, along the frame's tool line b from p_t]: seed()
  /// with windows leaves out the cells too near the tool plane to be sampled (the carved face)
  /// whose centre lies lower. -inf: the whole face (docs/slope_estimation.md section 2, "The
  /// face below the lip").
  double face_floor = -std::numeric_limits<double>::infinity();
  /// The wedge's base (docs/slope_estimation.md section 1, "The wedge's base"): the failure
  /// line of the slice's previous wedge, carried with the tool. In the tool's coordinates of a
  /// sample point, its distance D to the tool plane and its t along the tool line b from p_t
  /// [m], the line is base_cos D + base_sin t = base_c, and the unit normal
  /// (base_cos, base_sin) points into the wedge. A sample more than `fade` below the line is
  /// not binned into the slice, and the weights fall linearly to 0 over `fade` below it (with
  /// fade 0, no sample below it). The march itself still goes through such cells: only the
  /// sums leave them out. base_c = -inf (the default, and the fixed window): no bound.
  double base_cos = 0.0, base_sin = 0.0;
  double base_c = -std::numeric_limits<double>::infinity();  ///< [m]
  /// The least base_cos D + base_sin t a sample of the slice may have [m].
  double baseLimit() const { return base_c - fade; }
};

/// The base of a wedge whose tip lies at `tip_t` along the tool line b [m] and whose failure
/// line leaves the tip at the angle pi - (rho + beta) from b into the soil (the triangle's
/// angle at the tip; `rho_plus_beta` [rad]): sets SliceWindow::base_cos, base_sin and base_c of
/// `window`; no bound unless 0 < rho + beta < pi.
void setWedgeBase(SliceWindow& window, double tip_t, double rho_plus_beta);

/// The least sine faceFloor() takes: below it the floor stays 4 cells below the highest P_t.
inline constexpr double kFaceFloorMinSine = 0.25;
/// SliceWindow::face_floor of a slice with tool points `tp`: below its highest P_t by a cell
/// of depth measured along the tool line, dx / sin(angle), `sin_angle` the sine of the angle
/// between the tool line and the ground at the lip (at least kFaceFloorMinSine); +inf without
/// P_t. A removed vertex can lie up to a cell above the ground (an air vertex whose value rises
/// loses volume), and its P_t then up to dx / sin(angle) above the lip along the tool line:
/// the floor must stay below the lip, where the face's seeds are (docs/slope_estimation.md
/// section 2, "The face below the lip"). With `dx` alone a 30 deg blade lost every seed of half
/// its slices once such a vertex appeared, and with them their lines and half its force.
inline double faceFloor(const SliceToolPoints& tp, double dx, double sin_angle = 1.0) {
  return tp.count > 0 ? tp.top_t - dx / std::max(kFaceFloorMinSine, std::min(1.0, sin_angle))
                      : std::numeric_limits<double>::infinity();
}

struct SlopeOptions {
  double decay = 0.5;         ///< default window's weight exp(-distance / decay) [m] (estimate(index))
  double march = 3.0;         ///< farthest cell from the tool plane of any window this step [m]
  double alpha_max = 1.3962634;   ///< |alpha| clamp [rad] (80 deg): keeps the wedge on the +h side
  double parallel_min = 0.0349066;  ///< L closer than this to the tool line counts as parallel [rad] (2 deg)
};

/// One terrain surface sample (one marching-cubes cell).
struct SurfaceSample {
  Vec3 position = Vec3::Zero();  ///< mean of the cell's edge crossings (cellSurfacePoint) [m]
  Vec3 normal = Vec3::Zero();    ///< unit SDF gradient of the cell (towards the air)
  double distance = 0.0;         ///< to the tool plane, front side positive [m]
};

/// Weighted sums of 2D samples for the line fit (single pass).
struct LineAccumulator {
  double w = 0.0, wx = 0.0, wy = 0.0, wxx = 0.0, wxy = 0.0, wyy = 0.0;
  Vec2 wn = Vec2::Zero();        ///< weighted sum of the sample normals
  double best_weight = -1.0;     ///< largest rank seen
  Vec2 best = Vec2::Zero();      ///< the sample with the largest rank (nearest the tool)
  int count = 0;
  /// `rank` picks `best` (the weight itself unless given: the estimator passes the distance
  /// weight alone, so that the edge factors do not move the "nearest" sample).
  void add(const Vec2& p, const Vec2& normal, double weight, double rank = -1.0);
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

/// cutting.slope_window = "fixed": march min(cutting.slope_march, kMarchDecayLengths decay),
/// decay cutting.slope_decay, the same for every slice: all samples beyond 6 decay lengths
/// hold e^-6 = 0.25 % of the weight of a flat surface's samples, so marching them only costs
/// time. The default (3 m, 0.5 m) is exactly 6 lengths.
SliceWindow fixedWindow(double march, double decay);

/// cutting.slope_window = "wedge" (docs/slope_estimation.md): the window of a slice whose wedge
/// reaches `reach` [m] in front of the tool plane (l sin rho, l = d (cot rho + cot beta) its
/// surface length): march = reach + margin, decay = max(fraction reach, dx), the weights
/// fading to 0 over the margin (fade = margin), so that a row of cells entering or leaving the
/// window's far end changes the line continuously. The margin is margin_cells dx along the
/// slope line beyond the wedge's front, margin_cells dx sin rho from the tool plane
/// (`sin_rho`: of the slice's previous line), and at least one cell (min(margin_cells, 1) dx):
/// measured from the plane itself it reached margin_cells dx / sin rho along low ground, 0.61 m
/// for a 20 deg blade at dx 0.07 m.
/// The floor of one cell on the decay keeps a shallow wedge's fit from resting on the one
/// column of samples nearest the tool.
SliceWindow wedgeWindow(double reach, double dx, double margin_cells, double fraction, double sin_rho);

/// The slice's wedge geometry (docs/model.md section 3).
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
  bool buried = false;             ///< the top (top_t) lies more than 2 dx below L: the contact ends there
};

/// Intersect L with the tool line {tool_point + t tool_up}; the tip is at t = tip_t and the
/// highest P_t at t = top_t (a slice found buried is tested again by the caller with top_t
/// walked up the tool while soil is in front, CuttingModel::slopePhase). The tool is fully
/// buried (contact_top below the intersection; SliceGeometry::buried)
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
///
/// Speed (bench/bench_cutting.cpp; 5 m blade, dx = 0.05 m: ~10^4 cells, ~10^5 neighbour probes
/// per step), all without changing what is computed:
/// - Cells live in pages of 8^3, one per grid block (page (bi, bj, bk) holds the cells whose
///   corner 0 is in block (bi, bj, bk)), found by index arithmetic (each page remembers its
///   26 neighbour pages) instead of hashing.
/// - What depends on the grid values only (corner mask, marching-cubes sample position and
///   normal) is kept across steps: once per step a page compares the versions of the 8 blocks
///   its cells read (SparseGrid::blockVersion); a cell reads its corners again only when a
///   block it reads changed, and recomputes its sample only when those values differ from the
///   stored ones. The carve rewrites only the blocks around the tool, so most cells are reused.
/// - What depends on the frame (s, distance to the tool plane, flags, weight) is computed once
///   per step per cell touched, the weight once per sample (shared by overlapping windows).
/// - A stale cell's corners are compared with its stored sample only when it can be sampled
///   (kRecheck): the carved face's cells change every step but are only marched through.
/// - seed() looks at each cell around the removed vertices once: the cells a neighbour vertex
///   v - e_a (earlier in the (i, j, k)-ordered list) has seen are skipped.
/// - The sums, the edge weights and the touch of a cell whose grid data is current are
///   inlined into the march (the stale path, touchStale, is not).
/// - The face neighbours across the sign-changing edges come from a table per corner mask listing
///   the distinct cells in first-reached order, and each slice starts from its own bucket of
///   seeds, so the queue and the order of the sums are those of probing every edge: the
///   result is bit-identical to the per-step recomputation (checked on flat, inclined, dome,
///   cliff and buried scenes, and experiments/flat_cut.json's forces.json).
/// The cache assumes that a grid object passed to begin() again is the same grid (same
/// address, dims, origin and dx, version() not decreased); otherwise it is dropped, and it is
/// dropped when it exceeds 2048 pages (40 MB of cells: 8^3 cells of 40 bytes each).
class SlopeEstimator {
 public:
  SlopeEstimator() = default;
  SlopeEstimator(const SparseGrid& grid, const SlicingFrame& frame, const SlopeOptions& options) {
    begin(grid, frame, options);
  }
  /// Start a new step (drops every sample of the previous step; keeps the grid-derived cell
  /// cache, see above). `grid` and `frame` must outlive the step's estimate() calls, and the
  /// grid must not change between begin() and the last estimate() of the step.
  void begin(const SparseGrid& grid, const SlicingFrame& frame, const SlopeOptions& options);

  /// Collect the seed cells around the vertices of `removed` (call once per step). With a
  /// slice range (marchShared's), vertices whose cells cannot lie in those slices' strips are
  /// skipped.
  void seed(const std::vector<RemovedSample>& removed);
  void seed(const std::vector<RemovedSample>& removed, int k_lo, int k_hi);
  /// The same, leaving out cells that no window's face floor admits (windows[q] is the window
  /// of slice index_min + q, as marchShared's): they would not be marched.
  void seed(const std::vector<RemovedSample>& removed, int k_lo, int k_hi, const std::vector<SliceWindow>& windows);
  /// March slice `index` on its own from its seeds and fit its line, with the window
  /// (options.march, options.decay) or `window`. The visited sample ids are appended to
  /// `sample_ids` when non-null (see sample()). The reference for marchShared().
  SlopeLine estimate(int index, std::vector<int>* sample_ids = nullptr);
  SlopeLine estimate(int index, const SliceWindow& window, std::vector<int>* sample_ids = nullptr);

  /// One march for every slice of the frame (windows[q] is the window of slice index_min + q,
  /// window.march <= options.march): a single breadth-first traversal from all seeds through
  /// the surface cells that lie in some slice's strip within that slice's march, each sample
  /// binned into every slice whose strip and march hold its cell. Where a slice's own march
  /// (estimate()) reaches the same cells, the lines are equal (to the order of the sums).
  /// Then line(index) gives each slice's fit. With `record`, sharedSamples(index) lists them.
  /// Once per step (begin()): it caches per cell whether some window holds it.
  void marchShared(const std::vector<SliceWindow>& windows, bool record = false);
  /// The same for the slices k_lo..k_hi only (index_min <= k_lo <= k_hi <= index_max): the
  /// traversal goes through the cells of those slices' windows (the two lanes of the slope
  /// phase each march one half of the frame with an estimator of their own).
  void marchShared(const std::vector<SliceWindow>& windows, bool record, int k_lo, int k_hi);
  SlopeLine line(int index) const;
  const std::vector<int>& sharedSamples(int index) const { return shared_ids_[size_t(index - frame_->index_min)]; }

  const SurfaceSample& sample(int id) const { return samples_[size_t(id)]; }
  long cellsEvaluated() const { return touched_; }  ///< cells examined this step (read or cached)
  long samplesComputed() const { return long(samples_.size()); }
  size_t seedCount() const { return seeds_.size(); }
  const std::vector<int>& seedCells() const { return seeds_; }  ///< this step's seed cell ids, first-seen order
  size_t pageCount() const { return pages_.size(); }  ///< cell pages allocated (the cache's size)
  long pagesRecycled() const { return pages_recycled_; }  ///< idle pages given to new blocks so far
  /// Drop the grid-derived cache (begin() does so itself when the grid changes identity).
  void clearCache();
  /// March through all 18 edge-sharing neighbours instead of the face neighbours (takes
  /// effect at the next begin()): the reference for the test that the two reach the same cells.
  void setAllEdgeNeighbours(bool all) { all_edge_neighbours_ = all; }
  /// March down the carved face as well, as the march did before its face rule (takes effect
  /// at the next begin()): the tests' reference.
  void setWholeFace(bool whole) { whole_face_ = whole; }

 private:
  static constexpr int kPage = SparseGrid::kBlock;          ///< cells per page edge
  static constexpr int kPageCells = kPage * kPage * kPage;  ///< cells per page
  struct Cell {  // 40 bytes
    double s = 0.0;          ///< centre along w [m] (this step)
    double distance = 0.0;   ///< centre's distance to the tool plane [m] (this step)
    int32_t step = -1;       ///< step whose frame data (s, flags) this holds
    int32_t visit = -1;      ///< last estimate() (or seed()) call that visited it (counts across steps)
    int32_t sample = -1;     ///< index into samples_ (this step)
    int32_t slot = -1;       ///< index into slots_ (grid-derived sample, kept across steps)
    uint32_t generation = 0; ///< page generation its grid data was read in (0: never)
    uint8_t mask = 0;        ///< marching-cubes corner mask (bit c: corner c in soil)
    uint8_t flags = 0;       ///< kSurface | kMarchable | kSampleable (this step), kRecheck (kept)
  };
  static constexpr uint8_t kSurface = 1, kMarchable = 2, kSampleable = 4;
  /// marchShared(): whether some slice's strip and march hold the cell, once known this step.
  static constexpr uint8_t kWanted = 8, kWantedKnown = 16;
  /// The cell's corners changed since its slot was compared with them (kept across steps
  /// until sampleOf() compares them).
  static constexpr uint8_t kRecheck = 32;
  struct Page {
    Vec3i block = Vec3i::Zero();        ///< grid block of its corner-0 vertices
    std::array<uint32_t, 8> versions{}; ///< versions of blocks block + {0,1}^3 when last read
    uint32_t generation = 1;            ///< bumped whenever one of those versions changed
    std::array<uint32_t, 8> changed{};  ///< generation in which block t last changed (0: never)
    /// Per code (bit a: the cell is in the page's last layer along axis a): the largest
    /// changed[t] over the blocks t (bits of t within the code's) that such a cell reads.
    std::array<uint32_t, 8> changed_max{};
    int32_t checked = -1;               ///< step in which the versions were last compared
    std::array<const float*, 8> data{}; ///< this step: dense values of the 8 blocks, or null
    std::array<float, 8> uniform{};     ///< this step: the value of a uniform block
    /// This step: the values to read for each of the 8 blocks, data or a block of its uniform
    /// value (uniform_air_, uniform_soil_).
    std::array<const float*, 8> read{};
    std::unique_ptr<Cell[]> cells;      ///< kPageCells, x fastest (own allocation: never moves)
    std::array<int32_t, 27> near;       ///< pages of the 26 neighbour blocks: -1 none (outside), -2 not looked up
  };
  /// Grid-derived sample of a surface cell and the corner values it was computed from.
  struct Slot {
    std::array<float, 8> corners{};
    Vec3 position = Vec3::Zero();
    Vec3 normal = Vec3::Zero();
    bool valid = false;
  };
  int cellId(int i, int j, int k);  ///< touches the cell for this step; -1 unless all corners are in the grid
  int pageOf(int bi, int bj, int bk);
  int32_t recyclePage();  ///< a page idle for a while, emptied, or -1 (slope_estimation.cpp)
  size_t recycle_hand_ = 0;
  long pages_recycled_ = 0;
  // touch, placeCell, readCorners, recheckSlot and edgeWeightAt are defined inline in
  // slope_estimation.cpp, the only file that calls them.
  inline void touch(Cell& c, Page& page, int local, int i, int j, int k);  ///< local: (i, j, k)'s index in the page
  void touchStale(Cell& c, Page& page, int i, int j, int k);  ///< touch() of a cell whose grid data changed
  inline bool placeCell(Cell& c, int i, int j, int k);  ///< a surface cell's s, distance and flags this step
  /// The 8 corner values of the cell at local (li, lj, lk) of `page` (validated this step);
  /// false, without values, for a cell inside a uniform block (no surface).
  inline bool readCorners(const Page& page, int li, int lj, int lk, std::array<float, 8>& v) const;
  /// Compare the slot of cell `c` with its corners `v` (a new slot if it has none): an
  /// unequal one is marked for recomputation. Clears kRecheck.
  inline void recheckSlot(Cell& c, const std::array<float, 8>& v);
  int sampleOf(int cell_id);
  /// The cell's slot, its sample computed (a sampleable surface cell). Inline: the march asks
  /// once per sample, and almost always finds the slot current.
  const Slot& slotOf(int cell_id) {
    const Cell& c = cell(cell_id);
    if (!(c.flags & kRecheck)) {
      const Slot& slot = slots_[size_t(c.slot)];
      if (slot.valid) return slot;
    }
    return slotOfSlow(cell_id);
  }
  const Slot& slotOfSlow(int cell_id);  ///< slotOf(): the corners compared again, or the sample computed
  bool inWindow(int index, double s) const;
  /// Weight factor of a sampleable cell whose centre lies `distance` from the tool plane:
  /// 0 at the sample margin, 1 one cell beyond it (docs/slope_estimation.md).
  double nearRamp(double distance) const { return std::clamp((distance - sample_margin_) / grid_->dx(), 0.0, 1.0); }
  /// The edge factors of a sample's weight in slice `index` (docs/slope_estimation.md
  /// section 5): nearRamp(), the window's fade (SliceWindow::fade), and the fraction of the
  /// cell's width (dx along w, centre s) inside the slice's strip. Each is 0 where the cell
  /// leaves the march, so that the line changes continuously as the tool moves.
  /// `base`: the sample's base_cos D + base_sin t (SliceWindow), at least window.baseLimit().
  double edgeWeight(int index, double s, double distance, double base, const SliceWindow& window) const;
  inline double edgeWeightAt(double mid_s, double s, double distance, double base, const SliceWindow& window) const;  ///< mid_s: frame_->midS(index)

  const SparseGrid* grid_ = nullptr;
  const SlicingFrame* frame_ = nullptr;
  SlopeOptions options_;
  double half_window_ = 0.0;     ///< w_s/2 + dx/2 - 1e-9 dx [m] (begin())
  bool faces_only_ = true;       ///< march through face neighbours only (slope_estimation.cpp, NeighbourTable)
  bool all_edge_neighbours_ = false;  ///< setAllEdgeNeighbours()
  bool whole_face_ = false;           ///< setWholeFace()
  double march_margin_ = 0.0;    ///< 0.5 dx |n_t|_1: a cell whose centre is closer to the plane is cut by it [m]
  double sample_margin_ = 0.0;   ///< march_margin_ + dx [m]
  // Cache identity: the grid it was built from.
  const SparseGrid* cache_grid_ = nullptr;
  Vec3i cache_dims_ = Vec3i::Zero();
  Vec3 cache_origin_ = Vec3::Zero();
  double cache_dx_ = 0.0;
  uint64_t cache_version_ = 0;
  std::vector<int32_t> page_of_block_;  ///< per grid block: index into pages_, -1 none
  /// A block of +dx (air) and one of -dx (soil) values: what a uniform block reads as.
  std::vector<float> uniform_air_, uniform_soil_;
  /// Cell centres along each axis [m]: (origin + dx i) + dx / 2 per component (placeCell).
  std::vector<double> centre_x_, centre_y_, centre_z_;
  std::vector<Page> pages_;
  /// Per page (index as in pages_), its cells: cell(id) reads one pointer, not the page's.
  std::vector<Cell*> page_cells_;
  Cell& cell(int id) { return page_cells_[size_t(id) / kPageCells][size_t(id) % kPageCells]; }
  size_t last_block_ = size_t(-1);      ///< cellId's last block and its page (neighbours share it)
  int last_page_ = -1;
  /// Slots in chunks that never move, so that growth copies nothing (the store grows with the
  /// surface the march has seen: about 200 slots per step in experiments/flat_cut.json).
  struct SlotStore {
    static constexpr size_t kChunk = 4096;
    std::vector<std::unique_ptr<Slot[]>> chunks;
    size_t count = 0;
    Slot& operator[](size_t i) { return chunks[i / kChunk][i % kChunk]; }
    size_t size() const { return count; }
    void clear() {
      chunks.clear();
      count = 0;
    }
    void emplace_back() {
      if (count % kChunk == 0) chunks.push_back(std::make_unique<Slot[]>(kChunk));
      ++count;
    }
  };
  SlotStore slots_;
  /// Slots of cells that a later touch found no longer on the surface, reused before the
  /// store grows (cells left behind the tool are not touched again and keep theirs).
  std::vector<int32_t> free_slots_;
  void releaseSlot(Cell& c);
  int32_t step_ = 0;
  int32_t visit_counter_ = 0;
  long touched_ = 0;
  std::vector<SurfaceSample> samples_;
  std::vector<int> seeds_;       ///< marchable seed cells, first-seen order
  std::vector<uint8_t> looked_;  ///< seed(): per removed vertex, whether its cells were looked at
  /// seed(): per slice of the frame, the lowest face floor of the lane's slices whose strips
  /// can hold a cell around a vertex in it; empty: no floor.
  std::vector<double> seed_floor_;
  /// This step, per neighbour offset code (d + 1) . (1, 3, 9): whether a step between two
  /// cells of the face band goes down the face (begin()); the march does not take it.
  std::array<bool, 27> descends_{};
  std::array<bool, 256> faces_tool_{};  ///< this step, per corner mask: its surface faces the tool (begin())
  void seedCells(const std::vector<RemovedSample>& removed, int k_lo, int k_hi);
  /// Per slice index_min..index_max of the frame: its seeds (those in its window), in seeds_
  /// order, so a slice does not scan every seed of the blade. Built on the first estimate().
  std::vector<std::vector<int>> slice_seeds_;
  bool slice_seeds_built_ = false;
  void bucketSeeds();
  std::vector<int> queue_;
  /// Calls visit(neighbour cell id, its Cell) for the distinct face neighbours across the sign-changing edges of
  /// cell `id`, in the march order (touching them for this step).
  template <class Visit>
  void forEachNeighbour(int id, Visit&& visit);
  // marchShared(): per slice of the frame, its window, accumulated sums and (record) samples.
  std::vector<SliceWindow> windows_;
  std::vector<std::vector<int>> shared_ids_;
  /// marchShared(): per slice, frame_->midS(k) and its window's march [m] (the slice tests)
  std::vector<double> mid_s_, march_;
  /// marchShared(): per slice, what a sample's sum into it reads (its window's, formed once per
  /// step), and the sums themselves.
  struct SliceSums {
    Vec3 mid_origin = Vec3::Zero();     ///< frame_->midOrigin(k) [m]
    double strip_lo = 0.0, strip_hi = 0.0;  ///< midS(k) -/+ w_s / 2 [m]
    double march = 0.0, fade = 0.0, decay = 0.0;  ///< the window's [m]
    double base_cos = 0.0, base_sin = 0.0, base_c = 0.0, base_limit = 0.0;  ///< the window's base (base_c, limit [m])
    LineAccumulator acc;
  };
  std::vector<SliceSums> slice_sums_;
};

}  // namespace terracut
