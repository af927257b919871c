// The discretised 3D cutting model (paper, "Discretisation of the Model" and "Terrain Slope
// Estimation"): overlap analysis -> slicing -> slope estimation -> one FEE wedge per slice ->
// total force and moment on the tool. Geometry and sign conventions: docs/model.md sections 3 and 5.
//
// Choices (also in docs/model.md sections 2 and 5, docs/slope_estimation.md, docs/wedge_physics.md):
// - Tool plane: the least-squares fit of P_t (fitToolPlane); with fewer than 3 points or a
//   degenerate spread (a blade touching along a line) the pose's front normal through the
//   centroid of P_t. Then refit to the points on the pushing face (refineToolPlane): the
//   plate's edge and back faces would tilt it, and a shallow cut leaves it undetermined (the
//   pose normal is used then).
// - Tool tip per slice: the lowest P_t along the tool line, extended down to the tool's
//   edge with the tool's SDF (edgeBelow: P_t lags the edge by up to a cell when the tool
//   moves along its own line, e.g. 0.018 m at dx = 0.05 m cutting up a 30 deg slope).
// - Slice centre: the middle of the part of the tool line that is in the soil (tip to the
//   intersection with L, or to the top of P_t for a buried tool), on the slice's mid-plane;
//   the slice velocity v + omega x r is taken there (inactive slices: at the tip). The force
//   acts at FeeResult::lever_fraction of that segment from the tip (applicationPoint).
// - Velocity effect: solveFeeWithVelocity in the mode cutting.velocity_beta, given the slice
//   index's beta of the last step it was active.
// - Surcharge: a load profile along L per slice when the step has one (Q(beta) inside the
//   minimisation), else Q per slice (applySurcharge).
// - Retreating slices: the passive force is gated on the approach speed (gateOnApproach)
//   unless the step input turns it off (dynamic tools).
// - Dynamic tool: Eq. 3 along the motion the tool attempts, at no less than the incipient
//   speed (CuttingStepInput::attempted, incipientVelocity); the wedge's velocity from the
//   tool's actual one.
// - Slice force: toolForcePerWidth (docs/model.md section 5) times the slice's width (w_s clipped to the
//   submerged width), mapped to 3D by the slice's (h, u) axes.
// - Buried tool: when the march finds no surface sample in a slice and the soil continues
//   above the tool's top (the highest P_t), the surface is found by probing straight up
//   (probeSurfaceAbove) and L is taken horizontal through that point; the wedge runs from the
//   tip to L, the contact (and the application point) covers the tool only.
// - Slope window per slice (cutting.slope_window, docs/slope_estimation.md): "wedge" follows
//   the slice's own wedge reach from its previous step (sliceWindows), "fixed" is one march
//   and decay for all; one shared surface march serves every slice (marchShared).
// - Wedge footprint (white line, particle spawn line, surcharge strip): footprint(); where
//   beta is singular or at an end of its interval it takes the last regular beta or the
//   Rankine angle and never reaches beyond the march window.
// - Means: plain means over the active slices.
#include "cutting/cutting_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/stopwatch.h"
#include "cutting/slicing.h"
#include "cutting/slope_estimation.h"

namespace terracut {

namespace {
/// Smallest beta for the white line's cot beta [rad]: beta is at least this in any wedge the
/// minimiser returns; it only guards an inactive or degenerate result.
constexpr double kMinLineBeta = 1e-3;

// A tool whose thinnest wall (ToolShape::thinnest: a plate's thickness, a mesh's thinnest
// wall) is at most 0.3 dx: edgeBelow's `thin` for the tip walk, formed once per step.
bool thinTool(const ToolShape& tool, double dx) { return tool.thinnest() <= 0.3 * dx; }

// edgeBelow's inset for a thin tool (below): 0.1 dx where that is clearly inside, else the
// deepest of 24 points along -normal within 0.3 dx of the start.
double thinInset(const ToolShape& tool, const Pose& pose, const Vec3& start, const Vec3& normal, double dx) {
  double inset = 0.1 * dx;
  double deepest = tool.sdf(pose.toLocal(start - inset * normal), nullptr);
  if (deepest < -0.01 * inset) return inset;
  constexpr int kSamples = 24;
  for (int m = 1; m <= kSamples; ++m) {
    const double behind = 0.3 * dx * m / kSamples;
    const double v = tool.sdf(pose.toLocal(start - behind * normal), nullptr);
    if (v < deepest) deepest = v, inset = behind;
  }
  return inset;
}

// The lowest P_t lags the tool's real edge when the tool moves along its own line (the
// vertices below the edge then lose no volume): walk from that point down the tool line, just
// inside the tool's front face, while the point stays inside the tool (its SDF at the end
// pose), and return how far the edge lies below [m] (past two cells only while soil is in
// front: below).
// 0 when the start is not inside the tool (a P_t point of an earlier sub-step).
// The walk runs `inset` = a tenth of a cell behind the plane through the start (the tool plane
// fitted to P_t). With `thin` (thinTool, for the tip walk), where that point is not clearly
// inside (its SDF above -inset / 100: the plate's back face lies there, or a plane fitted to a
// few P_t lies in front of the plate's face, so that the walk ran along the face at SDF ~ 0
// and stopped on round-off), the inset is the deepest point of the tool along the normal
// within 0.3 dx of the start (24 samples). Without this the edge was missed in one step of
// every dx / (v dt) for a 1 cm plate at dx 0.1 m: the tip stayed a cell up and the force fell
// by half (hard cases thin_tool and thin_walled_mesh, docs/hostile_input.md). Thicker tools walk
// as before: for them the start is often not inside at 0.1 dx (a lowest P_t at the edge), and
// searching there cost 24 SDF evaluations per slice for nothing (the overlap phase 1.3-2x
// slower, same forces).
//
// A thin tool's P_t are also sparse: its front sweeps a sliver of about v dt + its thickness
// per step, about one vertex per slice and step for a 1 cm plate at dx 0.1 m and 2 cm per
// step, anywhere along the submerged length. So the lowest P_t can lie many cells above the
// edge (2.35 dx in one slice in two steps of twenty in the hard case thin_tool, where the walk
// of two cells ended 0.48 dx short: depth 0.259 m instead of 0.300, the step's force 2.6 %
// low). A thick tool's P_t are sparse at its sides: a vertex column inside the tool within
// dx/2 of a side face keeps the side's distance once carved (its value no longer changes, so it
// gives no P_t), and in front of a nearly vertical face only the vertices within dx/2 of it
// lose volume, none in the steps where the face lies between two vertex planes. So an edge
// slice's lowest P_t could lie at the surface: experiments/excavator_cut.json at dx 0.1 m with
// the grid moved 0.0123 m along the width had its edge slice 0.19 m deep for 0.64 m in 12
// steps (the step's normal force 1.8 % low), and the hard case rho_near_singular's first step
// 0.275 m for 0.3 m. With `grid` the walk may go on past two cells, to the tool's whole
// length (its local box's diagonal), while the soil in front of the face goes on too (the grid
// value a cell in front of the plane negative); until 2026-12-24 (ninth session) only for thin tools. The
// first two cells are walked as before; the walk's end is then checked for soil in front
// (below): a tool whose lower part hangs in a void touches soil only above it.
double edgeBelow(const ToolShape& tool, const Pose& pose, const Vec3& start, const Vec3& down,
                 const Vec3& normal, double dx, bool thin, const SparseGrid* grid = nullptr) {
  // just inside the face: the SDF is negative there
  const double inset = thin ? thinInset(tool, pose, start, normal, dx) : 0.1 * dx;
  const bool far = grid != nullptr;
  const double near_limit = 2.0 * dx;
  // Soil a cell in front of the face at the walk's point t. Outside the grid the ground is
  // unknown (docs/slope_estimation.md section 4): it does not end the walk.
  auto soil = [&](double t) {
    const Vec3 q = start + t * down + dx * normal;
    const Vec3 g = (q - grid->origin()) / dx;
    const Vec3 hi = (grid->dims() - Vec3i::Ones()).cast<double>();
    if (!(g.array() >= 0.0).all() || !(g.array() <= hi.array()).all()) return true;
    return gridValueTrilinear(*grid, q) < 0.0;
  };
  auto inside = [&](double t) {
    const Vec3 p = start + t * down;
    if (tool.sdf(pose.toLocal(p - inset * normal), nullptr) >= 0.0) return false;
    return t <= near_limit || soil(t);
  };
  if (!inside(0.0)) return 0.0;
  const Aabb box = tool.localBounds();
  const double step = 0.125 * dx, limit = far ? std::max(near_limit, (box.hi - box.lo).norm()) : near_limit;
  // The last t in [lo, hi] where `holds` is true, given it holds at lo and not at hi (20 halvings).
  auto lastTrue = [](double lo, double hi, auto&& holds) {
    for (int i = 0; i < 20; ++i) {
      const double mid = 0.5 * (lo + hi);
      (holds(mid) ? lo : hi) = mid;
    }
    return lo;
  };
  double lo = 0.0;
  while (lo + step <= limit && inside(lo + step)) lo += step;
  if (lo + step <= limit) lo = lastTrue(lo, lo + step, inside);
  // The walk's end must have soil in front of it (checked once: in the common case the
  // edge is in soil); else the tool's lower part hangs in a void, and the walk ends where
  // the soil in front ends. Where the start has none in front either (a contact within a
  // cell of the surface, where a cell's values do not resolve it), the walk stands.
  if (grid && lo > 0.0 && !soil(lo) && soil(0.0)) lo = lastTrue(0.0, lo, soil);
  return lo;
}

// Where `start` is not inside the tool (edgeBelow's test, a tenth of a cell or the thin inset
// behind the plane through it), the offset along `up` [m] to the nearest part of the tool on
// the tool line, to 1e-6 of a cell: below it first (within `down_limit`: a start beside the
// tool above a side that leans across the plane), else above it (within `up_limit`: a start
// below the tool's lower boundary where that rises across the slice); each a walk in eighths
// of a cell to the first inside point, bisected back; where neither finds it, below again as
// far as `far_down_limit` (a start above a short stretch of the tool near its lowest corner:
// beside a rolled plate's deep corner, whose side leans inwards as it rises, the tool crosses
// an edge slice's mid-plane only within a few centimetres of the corner). 0 where the start is
// inside, or within 1e-6 of a cell below the tool (on a lower face: at the edge already), or
// where no walk finds the tool; -1e-6 dx where it is that close above it.
double enterTool(const ToolShape& tool, const Pose& pose, const Vec3& start, const Vec3& up, const Vec3& normal,
                 double dx, bool thin, double up_limit, double down_limit, double far_down_limit) {
  auto inside = [&](double t) {
    const Vec3 p = start + t * up;
    const double inset = thin ? thinInset(tool, pose, p, normal, dx) : 0.1 * dx;
    return tool.sdf(pose.toLocal(p - inset * normal), nullptr) < 0.0;
  };
  const double eps = 1e-6 * dx;
  if (inside(0.0) || inside(eps)) return 0.0;
  if (inside(-eps)) return -eps;
  const double step = 0.125 * dx;
  // The first inside point of the walk t = sign * (step, 2 step, ...) within `limit`, or 0.
  auto walk = [&](double sign, double limit) {
    double hi = step;
    while (hi <= limit && !inside(sign * hi)) hi += step;
    if (hi > limit) return 0.0;
    double lo = hi - step;  // outside at lo, inside at hi
    for (int i = 0; i < 20; ++i) {
      const double mid = 0.5 * (lo + hi);
      (inside(sign * mid) ? hi : lo) = mid;
    }
    return sign * hi;
  };
  const double down = walk(-1.0, down_limit);
  if (down != 0.0) return down;
  const double above = walk(1.0, up_limit);
  if (above != 0.0 || !(far_down_limit > down_limit)) return above;
  return walk(-1.0, far_down_limit);
}

// The surcharge of slice `index` (issue 12): its load profile along L when the step has one
// (Q(beta) inside the minimisation), else the per-slice Q.
void applySurcharge(const CuttingStepInput& input, int index, WedgeInput* in) {
  if (input.surcharge_profile) {
    const auto it = input.surcharge_profile->find(index);
    if (it != input.surcharge_profile->end()) {
      in->profile = &it->second;
      return;
    }
  }
  if (input.surcharge) {
    const auto it = input.surcharge->find(index);
    if (it != input.surcharge->end()) in->Q = it->second;
  }
}

// Centre of slice k's strip clipped to the submerged width, relative to its mid-plane [m]
// (issue 12: the surcharge of an edge slice is collected over the clipped strip).
double stripOffset(const SlicingFrame& frame, int k) {
  const double s_lo = std::max(k * frame.slice_width, frame.width_min);
  const double s_hi = std::min((k + 1) * frame.slice_width, frame.width_max);
  return s_hi > s_lo ? 0.5 * (s_lo + s_hi) - frame.midS(k) : 0.0;
}

// How far above `start` the tool goes on in soil along `up` [m]: steps of dx / 8, at most two
// cells, while the point a tenth of a cell behind the tool plane is inside the tool and the
// grid value a cell in front of it is soil (trilinear; outside the grid: unknown ground, which
// stops the walk). 0 where the start has no soil in front.
double soilAlongTool(const ToolShape& tool, const Pose& pose, const SparseGrid& grid, const Vec3& start, const Vec3& up,
                     const Vec3& normal) {
  const double dx = grid.dx(), step = 0.125 * dx;
  const Vec3 hi = (grid.dims() - Vec3i::Ones()).cast<double>();
  auto holds = [&](double t) {
    const Vec3 p = start + t * up;
    if (tool.sdf(pose.toLocal(p - 0.1 * dx * normal), nullptr) >= 0.0) return false;
    const Vec3 q = p + dx * normal;
    const Vec3 g = (q - grid.origin()) / dx;
    if (!(g.array() >= 0.0).all() || !(g.array() <= hi.array()).all()) return false;
    return gridValueTrilinear(grid, q) < 0.0;
  };
  double t = 0.0;
  while (t + step <= 2.0 * dx + 1e-12 * dx && holds(t + step)) t += step;
  return t;
}

// Where the slice force acts (issue 12, docs/wedge_physics.md): each FEE term at its own
// resultant along the contact segment (tip to contact_top, length c) of the submerged
// segment (tip to the slope line, length L = d / sin rho). The weight term's pressure grows
// linearly from 0 at L to its maximum at the tip, p(x) ~ L - x (x from the tip), so over the
// contact its resultant is at x_w = (L c^2 / 2 - c^3 / 3) / (L c - c^2 / 2) (= L / 3 for an
// emerging tool, c = L); the uniform terms act at c / 2. Weighted by the terms' shares of F
// (they share cos delta').
Vec3 applicationPoint(const SlicingFrame& frame, int index, const SliceGeometry& g, const FeeResult& fr) {
  const double c = (g.contact_top - g.tip).norm();
  const double L = std::max(g.submerged_length, c);
  double x = 0.5 * c;
  if (c > 0.0 && fr.weight_share > 0.0) {
    const double x_w = (0.5 * L * c * c - c * c * c / 3.0) / (L * c - 0.5 * c * c);
    x = fr.weight_share * x_w + (1.0 - fr.weight_share) * 0.5 * c;
  }
  const Vec2 up = c > 0.0 ? Vec2((g.contact_top - g.tip) / c) : Vec2::Zero();
  return frame.to3D(index, g.tip + x * up) + stripOffset(frame, index) * frame.width_axis;
}

}  // namespace

CuttingModel::CuttingModel(const SoilParams& soil, const CuttingConfig& config, const ToolShape& tool)
    : soil_(soil), config_(config), tool_(&tool) {}

/// The step's slicing frame, per-slice tool points and, after the slope phase, geometry and
/// windows (index q = slice index_min + q).
struct CuttingModel::StepSlices {
  SlicingFrame frame;
  std::vector<SliceToolPoints> tool_points;
  Vec2 tool_up2 = Vec2::Zero();        ///< tool line direction in (h, u)
  std::vector<SliceGeometry> geometry;
  std::vector<SliceWindow> windows;
  Pose pose;                           ///< the tool's pose at the step's end
  /// Per slice: where the walk up the tool from its highest P_t starts (soilAlongTool; on the
  /// tool plane, at the middle of the slice's clipped strip) [m]
  std::vector<Vec3> top_walk_start;
};

CuttingResult CuttingModel::evaluate(const SparseGrid& grid, const CarveResult& carve,
                                     const CuttingStepInput& input) {
  CuttingResult res;
  if (!config_.enabled || carve.removed.empty()) return res;
  lanes().prepare();  // wakes the helper if it went to sleep: the tool plane fit is the first parallel part
  const Stopwatch t_overlap;
  StepSlices st = overlapPhase(grid, carve, input, res);
  toolPointsPhase(grid, input, st, res);
  res.ms_overlap = t_overlap.ms();
  const Stopwatch t_slope;
  slopePhase(grid, carve, st, res);
  res.ms_slope = t_slope.ms();
  const Stopwatch t_fee;
  feePhase(input, st, res);
  res.ms_fee = t_fee.ms();
  return res;
}

// ---- overlap analysis and slicing (docs/model.md section 2, steps 4-5) -------------------------------------
CuttingModel::StepSlices CuttingModel::overlapPhase(const SparseGrid& grid, const CarveResult& carve,
                                                    const CuttingStepInput& input, CuttingResult& res) const {
  const Vec3 pose_normal = input.pose.dirToWorld(Vec3::UnitZ());
  const Vec3 pose_width = input.pose.dirToWorld(Vec3::UnitX());
  // The fit (the least-squares plane of P_t, logged) and its refinement from the pushing
  // face's points read the removed samples only, not each other's results: one lane each.
  // Where the refinement succeeds, the frame and the per-slice tool points follow from it
  // alone (below), so its lane forms them too while the fit, the longer of the two, runs on
  // the caller (docs/performance.md).
  Vec3 refined_point = Vec3::Zero(), refined_normal = Vec3::Zero();
  bool refined = false;
  StepSlices st;
  const double tool_point_window = 0.5 * (config_.slice_width + grid.dx());
  lanes().run([&] { res.plane = fitToolPlane(carve.removed, input.gravity, pose_normal, pose_width); },
              [&] {
                refined = refineToolPlane(carve.removed, grid.dx(), pose_normal, refined_point, refined_normal);
                if (!refined) return;
                st.frame = makeSlicingFrame(refined_point, refined_normal, input.pose, input.gravity,
                                            config_.slice_width, carve.removed);
                snapToToolSides(st.frame, input.pose, grid, carve.removed);
                st.tool_points = sliceToolPoints(st.frame, carve.removed, tool_point_window);
              });
  if (refined) {
    const SlicingFrame& frame = st.frame;
    res.plane_point = frame.plane_point;
    res.plane_normal = frame.plane_normal;
    res.width_axis = frame.width_axis;
    res.width_fallback = frame.width_fallback;
    st.tool_up2 = frame.dirTo2D(frame.tool_up);
    return st;
  }
  Vec3 plane_point = res.plane.point, plane_normal = res.plane.normal;
  if (!res.plane.valid) {
    plane_point = Vec3::Zero();
    for (const RemovedSample& r : carve.removed) plane_point += r.tool_point;
    plane_point /= double(carve.removed.size());
    plane_normal = pose_normal;
  }
  // Not refined: no point in front of a pushing face (all P_t from vertices carved to air, or
  // a tool moving along its face so that its edge does the cutting): the fit of edge and back-face
  // points is not the tool plane; the pose normal is, through the tool's front face. The
  // centroid of P_t lies inside the tool (tip- and back-face points), up to 3.7 cm behind
  // the 8 cm plate's front face in experiments/excavator_cut.json's first steps, which moved
  // the slope line's intersection and the depth back and forth from step to step; on a plane
  // behind the face the tip (edgeBelow) lands on the tip face, lower than the edge by the
  // offset times the normal's vertical part. So: from the front-most P_t along the normal,
  // walk with the tool's SDF to where the tool ends (the front face; a tip- or back-face
  // point lies up to the plate's thickness behind it).
  const RemovedSample* front_most = nullptr;
  plane_normal = pose_normal;
  double front = -std::numeric_limits<double>::infinity();
  for (const RemovedSample& r : carve.removed) {
    const double f = (r.tool_point - plane_point).dot(plane_normal);
    if (f > front) front = f, front_most = &r;
  }
  plane_point += front * plane_normal;
  st.frame = makeSlicingFrame(plane_point, plane_normal, input.pose, input.gravity, config_.slice_width,
                              carve.removed);
  if (front_most) {
    // Probe just inside: a tenth of a cell up the tool line (off a tip face) and along the
    // normal (off a back face); a front-face point is then already outside, shift 0.
    const double inset = 0.1 * grid.dx();
    const Vec3 start = front_most->tool_point + inset * st.frame.plane_normal;
    if (tool_->sdf(input.pose.toLocal(start + inset * st.frame.tool_up), nullptr) < 0.0)
      st.frame.plane_point += (inset + edgeBelow(*tool_, input.pose, start, st.frame.plane_normal,
                                                 -st.frame.tool_up, grid.dx(), false)) *
                              st.frame.plane_normal;
  }
  snapToToolSides(st.frame, input.pose, grid, carve.removed);
  const SlicingFrame& frame = st.frame;
  res.plane_point = frame.plane_point;
  res.plane_normal = frame.plane_normal;
  res.width_axis = frame.width_axis;
  res.width_fallback = frame.width_fallback;
  st.tool_points = sliceToolPoints(frame, carve.removed, tool_point_window);
  st.tool_up2 = frame.dirTo2D(frame.tool_up);
  return st;
}

// The tool's side at each end of the P_t extent, and that end moved to it where it lies within
// a cell and a half (snapWidthToTool): the vertex columns are dx apart along each axis, so along
// a w at any angle to the grid a column lies within sqrt(2) dx of the side.
// The side is that of the tool's local bounds (a plate's box) below the highest P_t near that
// end (within the reach), along the tool line: the box clipped by the plane t = t_top, which
// contains w, its extent along w from its corners below the plane and its edges' crossings of
// it. The 8 corners alone are not the side in the soil where a side is not perpendicular to w:
// a plate rolled 10 deg about the direction of travel, its length direction then leaning
// 0.15 m sideways per metre, has its top corners, out of the soil, 0.15 m beyond the side at the
// ground, and the snap to them made two slices of air beside the blade, with forces (8 % of
// the step's).
void CuttingModel::snapToToolSides(SlicingFrame& frame, const Pose& pose, const SparseGrid& grid,
                                   const std::vector<RemovedSample>& removed) const {
  const double dx = grid.dx();
  const Aabb b = tool_->localBounds();
  if (b.empty() || frame.count() == 0 || removed.empty()) return;
  std::array<double, 8> cs{}, ct{};
  for (int c = 0; c < 8; ++c) {
    const Vec3 x = pose.toWorld(b.corner(c));
    cs[size_t(c)] = frame.sCoordinate(x);
    ct[size_t(c)] = (x - frame.plane_point).dot(frame.tool_up);
  }
  const double reach = 1.5 * dx;
  double t_top[2] = {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  const RemovedSample* top_point[2] = {nullptr, nullptr};
  for (const RemovedSample& r : removed) {
    const double s = frame.sCoordinate(r.tool_point);
    const double t = (r.tool_point - frame.plane_point).dot(frame.tool_up);
    if (s <= frame.width_min + reach && t > t_top[0]) t_top[0] = t, top_point[0] = &r;
    if (s >= frame.width_max - reach && t > t_top[1]) t_top[1] = t, top_point[1] = &r;
  }
  // The highest P_t lies up to a cell below or above the ground (which vertices near the
  // surface lose volume follows the tool's place among them, step by step): the top is moved
  // to the ground's height two cells in front of the tool plane (clear of the values the carve
  // re-distanced next to the tool; one cell in front moved the top by a few millimetres from
  // step to step). On the line along b through q0, two cells along the normal from the top
  // P_t's place on the plane, the grid's trilinear value changes sign at t_p + z (searched
  // within 2 dx + lift / (b . up), bisected; the top kept where it does not, or off the grid),
  // and the top is the point of the tool line at that height: t_top = t_p + z + lift / (b . up),
  // lift = 2 dx (n . up) the height of q0 above the top's place on the plane. The ground is taken
  // as level over those two cells. Without it a plate rolled 15 deg at dx 0.05 m had its edge
  // slice 0.013 m (a cell times tan 15 deg) narrower in one step of five, the step's force 2.4 %
  // higher. The crossing's t on the line through q0 was first taken for the tool plane's, but
  // that line is `lift` higher, so the ground lies lift / (b . up) lower on it (1.15 dx at rake
  // 60 deg, 2.4 dx at 40): the box was clipped below the ground and a rolled plate's lower
  // corner cut off. A 1.42 m plate at rake 40.6 deg rolled 20.5 deg then had its side 0.16 m
  // inside the wetted width, the edge slice's extent that of its P_t alone, and the force 3 %
  // low in one step of five. (A search straight down from q0 instead comes within a cell of the
  // plane at the ground on such a plate, among the values of vertices inside the tool, and
  // missed the ground.) A tool line rising less than 0.1 per unit length (a plate lying within
  // 6 deg of level) maps a height to a t ten times as uncertain: the top is not moved.
  const Vec3 hi_index = (grid.dims() - Vec3i::Ones()).cast<double>();
  auto value = [&](const Vec3& q, double* v) {
    const Vec3 g = (q - grid.origin()) / dx;
    if (!(g.array() >= 0.0).all() || !(g.array() <= hi_index.array()).all()) return false;
    *v = gridValueTrilinear(grid, q);
    return true;
  };
  const double rise = frame.tool_up.dot(frame.up);                 // b . up
  const double lift = 2.0 * dx * frame.plane_normal.dot(frame.up);  // height(q0) - height(p on the plane) [m]
  for (int e = 0; e < 2 && rise >= 0.1; ++e) {
    if (!top_point[e]) continue;
    const Vec3& p = top_point[e]->tool_point;
    const Vec3 q0 = p - frame.planeDistance(p) * frame.plane_normal + 2.0 * dx * frame.plane_normal;
    double v0;
    if (!value(q0, &v0) || v0 == 0.0) continue;
    const double dir = v0 < 0.0 ? 1.0 : -1.0;  // soil: up to the ground; air: down to it
    const double step = 0.25 * dx;
    const int steps = int(std::ceil((2.0 * dx + std::abs(lift) / rise) / step));
    double lo = 0.0, hi = 0.0, v = v0;
    bool found = false;
    for (int m = 1; m <= steps; ++m) {
      hi = m * step;
      if (!value(q0 + dir * hi * frame.tool_up, &v)) break;
      if ((v < 0.0) != (v0 < 0.0)) { found = true; break; }
      lo = hi;
    }
    if (!found) continue;
    for (int i = 0; i < 30; ++i) {  // lo on the start's side, hi past the crossing
      const double mid = 0.5 * (lo + hi);
      double vm;
      value(q0 + dir * mid * frame.tool_up, &vm);
      ((vm < 0.0) == (v0 < 0.0) ? lo : hi) = mid;
    }
    t_top[e] += dir * 0.5 * (lo + hi) + lift / rise;
  }
  double side[2] = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (int e = 0; e < 2; ++e) {
    const double top = t_top[e];
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    auto take = [&](double s) { lo = std::min(lo, s), hi = std::max(hi, s); };
    for (int c = 0; c < 8; ++c) {
      if (ct[size_t(c)] <= top) take(cs[size_t(c)]);
      for (int axis = 0; axis < 3; ++axis) {  // the box's 12 edges: corner pairs differing in one bit
        const int d = c | (1 << axis);
        if (d == c) continue;
        const double ta = ct[size_t(c)], tb = ct[size_t(d)];
        if ((ta - top) * (tb - top) < 0.0) take(cs[size_t(c)] + (top - ta) / (tb - ta) * (cs[size_t(d)] - cs[size_t(c)]));
      }
    }
    side[e] = e == 0 ? lo : hi;
  }
  if (!(side[0] <= side[1])) return;  // no part of the box below a top (cannot happen with P_t on it)
  snapWidthToTool(frame, side[0], side[1], 1.5 * dx);
}

// Per slice: index, axes, width, and the tip walked down to the tool's edge (edgeBelow).
void CuttingModel::toolPointsPhase(const SparseGrid& grid, const CuttingStepInput& input, StepSlices& st,
                                   CuttingResult& res) const {
  const SlicingFrame& frame = st.frame;
  const int n = frame.count();
  res.slices.resize(size_t(n));
  // Each slice writes its own record and tool points. The walks take a fraction of a
  // microsecond each: two contiguous halves (forRanges), not one claim per slice
  // (docs/performance.md, "Small per-slice loops and the carve's lanes on two threads").
  const bool thin = thinTool(*tool_, grid.dx());
  st.pose = input.pose;
  st.top_walk_start.assign(size_t(n), Vec3::Zero());
  // The highest t any part of the tool reaches along the tool line (its local bounds' corners)
  // [m], and the lowest: how far up, and at last down, a slice's tip walk may look for the tool
  // (enterTool below).
  double tool_t_max = -std::numeric_limits<double>::infinity(), tool_t_min = std::numeric_limits<double>::infinity();
  const Aabb bounds = tool_->localBounds();
  if (!bounds.empty()) {
    for (int c = 0; c < 8; ++c) {
      const double t = frame.lineCoordinate(input.pose.toWorld(bounds.corner(c)));
      tool_t_max = std::max(tool_t_max, t), tool_t_min = std::min(tool_t_min, t);
    }
  }
  lanes().forRanges(n, n / 2, [&](int q) {
    const int k = frame.index_min + q;
    SliceRecord& rec = res.slices[size_t(q)];
    rec.index = k;
    rec.h_axis = frame.h_axis;
    rec.u_axis = frame.up;
    rec.width = frame.overlapWidth(k);
    rec.strip_offset = stripOffset(frame, k);
    SliceToolPoints& tp = st.tool_points[size_t(q)];
    if (tp.count > 0) {
      // Start on the tool plane (the lowest P_t may lie on the back face: an air vertex in
      // the trench behind a plate whose closest tool point is there; inset from the back
      // face the walk would start outside the tool and not move, leaving the tip up to a
      // cell above the edge), at the middle of the slice's overlap with the submerged width,
      // so that a P_t point on the tool's side face still starts inside the tool.
      const double s_lo = std::max(k * frame.slice_width, frame.width_min);
      const double s_hi = std::min((k + 1) * frame.slice_width, frame.width_max);
      const Vec3 on_plane = tp.tip_point - frame.planeDistance(tp.tip_point) * frame.plane_normal;
      const Vec3 start = on_plane + (0.5 * (s_lo + s_hi) - frame.sCoordinate(on_plane)) * frame.width_axis;
      // Where the burial test's walk up the tool starts (slopePhase, soilAlongTool).
      st.top_walk_start[size_t(q)] = start + (tp.top_t - tp.tip_t) * frame.tool_up;
      // A start outside the tool at the mid-plane (the lowest P_t of a strip lies where the tool
      // reaches deepest in it, and where the tool's lower boundary or a side crosses the slice
      // that point's place on the mid-plane can lie below the tool or beside it): the tip is the
      // tool's lowest point in the mid-plane, the slice's own. From the nearest part of the tool
      // on the tool line (enterTool: below within two cells, else above, as far as the tool
      // reaches along the line, at least the slice's P_t extent and a cell) the walk goes down to
      // the edge as before. The search above reaches the tool's top: in an edge slice beside a
      // rolled plate's leaning side the tool may first appear in its mid-plane near the ground,
      // above every P_t of the strip (those of its neighbours' vertices, deep), and a search
      // within their extent left the tip at the deepest of them, 0.31 m deep for the plate's
      // 0.004 m there. A tip found above the ground makes the slice inactive (no soil in it).
      // Where neither finds it, below again as far as the tool's lowest corner: the start above
      // the short stretch of the tool beside a rolled plate's deep corner (an edge slice 0.021 m
      // wide there lost its force, 4 % of the step's, in one step of five).
      const double up_limit = std::max(tp.top_t - tp.tip_t + grid.dx(), tool_t_max - tp.tip_t);
      const double shift = enterTool(*tool_, input.pose, start, frame.tool_up, frame.plane_normal, grid.dx(), thin,
                                     up_limit, 2.0 * grid.dx(), tp.tip_t - tool_t_min);
      tp.tip_t += shift;
      tp.tip_t -= edgeBelow(*tool_, input.pose, start + shift * frame.tool_up, -frame.tool_up, frame.plane_normal,
                            grid.dx(), thin, &grid);
    }
    rec.tip = frame.to3D(k, frame.to2D(k, frame.plane_point) + tp.tip_t * st.tool_up2);
    rec.centre = rec.tip;
  });
}

// ---- slope window per slice (docs/slope_estimation.md) --------------------------------------
// "wedge": the reach l sin rho of the slice's wedge in its previous step; on a slice's first
// step (or after a step without a wedge) that of the static wedge on flat ground: rho0 the
// angle between the tool line and the horizontal h axis, d0 the extent of the slice's P_t
// along the tool line plus one cell (P_t stops up to a cell short of the surface) times
// sin rho0, beta0 the static wedge's beta for (alpha 0, rho0, d0) (solveStaticFee; the
// Rankine angle pi/4 - phi/2 where it is singular or inactive), so the
// reach is d0 (cot rho0 + cot beta0) sin rho0. The Rankine angle alone is too steep for a
// rough blade: a vertical one with delta 20 deg has beta0 = 16 deg against 27.5 deg, a wedge
// 1.8x longer, which the first window would cut off.
std::vector<SliceWindow> CuttingModel::sliceWindows(const StepSlices& st, double dx) const {
  const int n = st.frame.count();
  std::vector<SliceWindow> windows = reachWindows(st, dx);
  // The seeds' floor (docs/slope_estimation.md section 2, "The face below the lip"): the
  // march starts from the cells of the carved face down to a cell of depth below the slice's
  // highest P_t, not from the whole face (and does not go down it: SlopeEstimator::begin).
  // The cell is measured along the tool line at the smaller of the angles the tool line makes
  // with the horizontal and with the slice's previous slope line (its rho), so that the floor
  // stays below the lip on low rakes and on ground falling towards the tool (faceFloor).
  const double sin_tool = std::sin(std::acos(std::clamp(-st.tool_up2.x(), -1.0, 1.0)));
  for (int q = 0; q < n; ++q) {
    const double* rho = previous_rho_.find(st.frame.index_min + q);
    const double sin_angle = rho ? std::min(sin_tool, std::sin(*rho)) : sin_tool;
    windows[size_t(q)].face_floor = faceFloor(st.tool_points[size_t(q)], dx, sin_angle);
  }
  return windows;
}

std::vector<SliceWindow> CuttingModel::reachWindows(const StepSlices& st, double dx) const {
  const int n = st.frame.count();
  if (config_.slope_window == SlopeWindowMode::Fixed) {
    return std::vector<SliceWindow>(size_t(n), fixedWindow(config_.slope_march, config_.slope_decay));
  }
  std::vector<SliceWindow> windows(static_cast<size_t>(n), SliceWindow{});
  const double rho0 = std::acos(std::clamp(-st.tool_up2.x(), -1.0, 1.0));
  const double beta_r = 0.25 * std::numbers::pi - 0.5 * soil_.phi;
  for (int q = 0; q < n; ++q) {
    const int k = st.frame.index_min + q;
    const SliceToolPoints& tp = st.tool_points[size_t(q)];
    const PreviousWedge* previous = previous_wedge_.find(k);
    double reach, base_angle;
    if (previous) {
      reach = previous->reach;
      base_angle = previous->base_angle;
    } else {
      // + dx: P_t stops up to a cell short of the surface (intersectToolLine).
      const double d0 = std::max(0.0, tp.top_t - tp.tip_t + dx) * std::sin(rho0);
      double beta0 = beta_r;
      if (d0 > 0.0 && rho0 > 1e-6 && rho0 < std::numbers::pi - 1e-6) {
        WedgeInput in;
        in.rho = rho0;
        in.depth = d0;
        const FeeResult fr = solveStaticFee(soil_, in);
        if (fr.active && !fr.singular && fr.beta > 1e-3) beta0 = fr.beta;
      }
      reach = d0 * (std::cos(rho0) + std::sin(rho0) / std::tan(beta0));
      base_angle = rho0 + beta0;
    }
    // The margin runs along the slope line: its depth from the tool plane scales with sin rho
    // of the slice's previous line (on a first step, of the tool line against the horizontal).
    const double* rho = previous_rho_.find(k);
    windows[size_t(q)] =
        wedgeWindow(reach, dx, config_.slope_margin, config_.slope_decay_fraction, std::sin(rho ? *rho : rho0));
    // The wedge's base, carried with the tool: its failure line leaves this step's tip.
    if (tp.count > 0) setWedgeBase(windows[size_t(q)], tp.tip_t, base_angle);
  }
  return windows;
}

// ---- the split of the slices between the two half marches (docs/performance.md "Threads") ---
// A half's march costs about the samples of its slices: the split balances the sums over the
// two halves of each slice's samples in its previous step (splitIndex; a slice without one
// counts the cells of its window on flat ground). Window lengths alone left the dome's lanes
// 1.2-1.3x apart: the side of the blade on the dome samples a steeper, larger surface per
// metre of window. The split is kept from the previous step while its imbalance stays within
// kSampleSplitKeep of the best one's, so that it does not move with every small change of the
// counts (each move changes which half marches the slices next to it, and on non-planar
// ground the cells such a slice reaches, docs/slope_estimation.md section 2). It depends on
// the frame and the previous step's lines only, never on the thread count.
int balancedSplit(const std::vector<double>& cost, int index_min, int previous, double keep) {
  const int n = int(cost.size());
  std::vector<double> before(static_cast<size_t>(n) + 1, 0.0);  // cost of slices index_min .. index_min + q - 1
  for (int q = 0; q < n; ++q) before[size_t(q) + 1] = before[size_t(q)] + cost[size_t(q)];
  const double total = before[size_t(n)];
  auto imbalance = [&](int k) {
    const int q = std::clamp(k - index_min, 0, n);
    return std::abs(total - 2.0 * before[size_t(q)]);
  };
  const int index_max = index_min + n - 1;
  int best = index_min + n / 2;
  for (int k = index_min + 1; k <= index_max; ++k) {
    if (imbalance(k) < imbalance(best)) best = k;
  }
  if (n >= 2 && previous > index_min && previous <= index_max &&
      imbalance(previous) <= imbalance(best) + keep * total) {
    best = previous;
  }
  return best;
}

int CuttingModel::splitIndex(const StepSlices& st, double dx) {
  const int n = st.frame.count();
  std::vector<double> cost(static_cast<size_t>(n));
  for (int q = 0; q < n; ++q) {
    const int* previous = previous_samples_.find(st.frame.index_min + q);
    // Without a previous line: the samples of its window on flat ground, a cell per dx^2 of
    // the strip (w_s + dx wide) up to the window's march.
    cost[size_t(q)] = previous
                          ? double(*previous)
                          : st.windows[size_t(q)].march * (st.frame.slice_width + dx) / (dx * dx);
  }
  previous_split_ = balancedSplit(cost, st.frame.index_min, previous_split_, kSampleSplitKeep);
  return previous_split_;
}

// ---- slope estimation (docs/model.md section 2, step 6) -------------------------------------------------------
void CuttingModel::slopePhase(const SparseGrid& grid, const CarveResult& carve, StepSlices& st,
                              CuttingResult& res) {
  const SlicingFrame& frame = st.frame;
  const int n = frame.count();
  st.windows = sliceWindows(st, grid.dx());
  SlopeOptions options;
  options.decay = config_.slope_decay;
  options.march = 0.0;
  for (const SliceWindow& w : st.windows) options.march = std::max(options.march, w.march);
  // One march per lane (slope_estimation.h): lane 0 the slices below k_split, lane 1 the rest,
  // each with its own estimator and cell cache. The split depends on the frame, the windows
  // and the previous step's sample counts only, never on the thread count (splitIndex).
  const int k_split = splitIndex(st, grid.dx());
  has_boundary_ = true;
  boundary_point_ = frame.origin + (double(k_split) * frame.slice_width) * frame.width_axis;
  boundary_normal_ = frame.width_axis;
  st.geometry.assign(size_t(n), SliceGeometry{});
  // Per slice: the line of its lane's march, its intersection with the tool line and the
  // record (each slice writes its own). In the lane that marched it, right after the march:
  // the sums are still in that core's cache, and a loop of its own over the slices cost more
  // on two threads than the lines themselves (docs/performance.md, "Small per-slice loops and
  // the carve's lanes on two threads").
  auto sliceLine = [&](int q, const SlopeEstimator& estimator) {
    const int k = frame.index_min + q;
    SliceRecord& rec = res.slices[size_t(q)];
    const SliceToolPoints& tp = st.tool_points[size_t(q)];
    rec.window_march = st.windows[size_t(q)].march;
    rec.window_decay = st.windows[size_t(q)].decay;
    if (tp.count == 0 || !(rec.width > 1e-9 * frame.slice_width)) return;
    const Vec2 tool_point2 = frame.to2D(k, frame.plane_point);
    SlopeLine line = estimator.line(k);
    rec.samples = line.samples;
    if (line.samples == 0) {
      // Buried tool: no surface is connected to it. Probe upwards from a cell above its top.
      const Vec3 top = frame.to3D(k, tool_point2 + tp.top_t * st.tool_up2) + grid.dx() * frame.up;
      Vec3 hit;
      if (probeSurfaceAbove(grid, top, frame.up, config_.slope_march, &hit)) {
        line.samples = 1;
        line.point = line.nearest = frame.to2D(k, hit);
        line.direction = Vec2::UnitX();
        line.alpha = 0.0;
        line.weight_sum = 1.0;
        rec.probed = true;
      }
    }
    SliceGeometry g = intersectToolLine(line, tool_point2, st.tool_up2, tp.tip_t, tp.top_t, grid.dx(), options);
    if (g.buried) {
      // The highest P_t lags the top of the tool's part in soil where P_t are sparse (a
      // column inside the tool next to a side face, docs/model.md section 5), and the burial
      // test then took an emerging tool for a buried one: its contact ended more than two
      // cells below L. So a slice found buried is tested again with its highest P_t walked up
      // the tool line (at most two cells) while the point stays inside the tool with soil in
      // front: a buried tool's top stops the walk, an emerging one's does not. Only then: the
      // walk raises the top, so a slice not buried with top_t is not buried with the walked
      // top either, and its geometry does not depend on the top (intersectToolLine).
      const double walked = soilAlongTool(*tool_, st.pose, grid, st.top_walk_start[size_t(q)], frame.tool_up,
                                          frame.plane_normal);
      if (walked > 0.0)
        g = intersectToolLine(line, tool_point2, st.tool_up2, tp.tip_t, tp.top_t + walked, grid.dx(), options);
    }
    st.geometry[size_t(q)] = g;
    rec.alpha_raw = g.alpha_raw;
    rec.parallel = g.parallel;
    rec.alpha_clamped = g.clamped;
    if (!g.active) return;
    rec.active = true;
    rec.alpha = g.alpha;
    rec.rho = g.rho;
    rec.depth = g.depth;
    rec.submerged_length = g.contact_length;
    // On the centre of the slice's strip clipped to the submerged width, not on its mid-plane:
    // an edge slice's mid-plane can lie outside the tool (w_s 2 m on a 5 m blade: 0.75 m).
    rec.centre = frame.to3D(k, 0.5 * (g.tip + g.contact_top)) + rec.strip_offset * frame.width_axis;
    rec.application_point = rec.centre;
  };
  auto march = [&](int lane, int k_lo, int k_hi) {
    if (k_lo > k_hi) return;
    SlopeEstimator& e = estimators_[size_t(lane)];
    e.begin(grid, frame, options);
    e.seed(carve.removed, k_lo, k_hi, st.windows);
    e.marchShared(st.windows, false, k_lo, k_hi);
    for (int k = k_lo; k <= k_hi; ++k) sliceLine(k - frame.index_min, e);
  };
  lanes().run([&] { march(0, frame.index_min, k_split - 1); }, [&] { march(1, k_split, frame.index_max); });
  previous_samples_.clear();
  for (int q = 0; q < n; ++q) {
    if (st.tool_points[size_t(q)].count > 0) previous_samples_.set(frame.index_min + q, res.slices[size_t(q)].samples);
  }
  res.cells_evaluated = 0;
  if (frame.index_min <= k_split - 1) res.cells_evaluated += estimators_[0].cellsEvaluated();
  if (k_split <= frame.index_max) res.cells_evaluated += estimators_[1].cellsEvaluated();
}

// ---- FEE per slice, totals (docs/model.md section 2 step 7, docs/model.md section 5) ------------------------------------------
void CuttingModel::feePhase(const CuttingStepInput& input, const StepSlices& st, CuttingResult& res) {
  const SlicingFrame& frame = st.frame;
  const int n = frame.count();
  // Per slice on the lanes (each writes its own record and result; the per-slice history is
  // only read here), then the history and the totals in slice order.
  std::vector<FeeResult> results(static_cast<size_t>(n));
  // A solve takes about a microsecond: two contiguous ranges (forRanges), split where each
  // holds half of the active slices (the inactive ones cost next to nothing), not one claim
  // per slice (docs/performance.md, "Small per-slice loops and the carve's lanes on two
  // threads").
  int active = 0;
  for (const SliceRecord& rec : res.slices) active += rec.active ? 1 : 0;
  int split = 0;
  for (int seen = 0; split < n && seen < (active + 1) / 2; ++split) {
    seen += res.slices[size_t(split)].active ? 1 : 0;
  }
  lanes().forRanges(n, split, [&](int q) {
    SliceRecord& rec = res.slices[size_t(q)];
    rec.velocity = sliceVelocity(input.velocity, input.angular_velocity, input.pose.position,
                                 rec.centre, frame.width_axis);
    if (!rec.active) return;
    WedgeInput in;
    in.alpha = rec.alpha;
    in.rho = rec.rho;
    in.depth = rec.depth;
    applySurcharge(input, rec.index, &in);
    const double* prev = previous_beta_.find(rec.index);
    const double guess = prev ? *prev : -1.0;
    const Vec2 v_actual = frame.dirTo2D(rec.velocity);
    Vec2 v_eq3 = v_actual;
    if (input.attempted) {
      const Vec3 v_try = sliceVelocity(input.attempted_velocity, input.attempted_angular_velocity,
                                       input.pose.position, rec.centre, frame.width_axis);
      v_eq3 = incipientVelocity(frame.dirTo2D(v_try), soil_.c1);
    }
    FeeResult fr = solveFeeWithVelocity(soil_, in, v_eq3, guess, config_.velocity_beta);
    if (input.gate_approach) fr = gateOnApproach(fr, soil_.c1);
    rec.Q = fr.Q;
    rec.application_point = applicationPoint(frame, rec.index, st.geometry[size_t(q)], fr);
    // The wedge moves with the tool's actual motion (spawn velocity), not the attempted one.
    const double v_w = input.attempted ? wedgeSpeed(v_actual, in.alpha, in.rho, fr.beta_velocity) : fr.v_w;
    rec.wedge_velocity = v_w * frame.dirTo3D(failurePlaneUp(in.alpha, fr.beta_velocity));
    rec.beta = fr.beta;
    rec.delta_eff = fr.delta_eff;
    rec.v_bw = fr.v_bw;
    rec.singular = fr.singular;
    rec.clamped_negative = fr.clamped_negative;
    rec.force = rec.width * frame.dirTo3D(toolForcePerWidth(fr, in));
    rec.normal = rec.width * fr.normal_per_width;
    rec.tangential = rec.width * fr.tangential_per_width;
    results[size_t(q)] = fr;
  });
  double sum_depth = 0.0, sum_rho = 0.0, sum_alpha = 0.0, sum_delta = 0.0;
  previous_wedge_.clear();  // footprint() keeps this step's active slices only
  previous_rho_.clear();
  for (int q = 0; q < n; ++q) {
    SliceRecord& rec = res.slices[size_t(q)];
    if (!rec.active) continue;
    const FeeResult& fr = results[size_t(q)];
    if (fr.active) previous_beta_.set(rec.index, fr.beta);
    previous_rho_.set(rec.index, rec.rho);
    footprint(st, fr, q, rec);

    res.force += rec.force;
    res.torque += (rec.application_point - input.pose.position).cross(rec.force);
    res.normal += rec.normal;
    res.tangential += rec.tangential;
    ++res.slices_active;
    if (rec.singular) ++res.slices_singular;
    sum_depth += rec.depth;
    sum_rho += rec.rho;
    sum_alpha += rec.alpha;
    sum_delta += rec.delta_eff;
  }
  if (res.slices_active > 0) {
    const double a = double(res.slices_active);
    res.depth_mean = sum_depth / a;
    res.rho_mean = sum_rho / a;
    res.alpha_mean = sum_alpha / a;
    res.delta_eff_mean = sum_delta / a;
  }
}

// ---- wedge footprint: the white line, the particles' spawn line and surcharge strip ---------
// A regular beta (strictly inside (0, min(pi - (delta'+rho+phi), pi - rho)), not singular)
// gives l = d (cot rho + cot beta). Otherwise (singular: no interval or the cap; beta at an
// end of its interval) the wedge takes the slice's last regular beta, or the Rankine angle
// pi/4 - phi/2. Either way l is at most the slice's march window along L (window.march /
// sin rho): the slope line describes the terrain inside the window only, so a wedge reaching
// beyond it lies on ground the model has not seen (on a flank inclined near -phi a regular
// minimum sits at beta of 0.4-3 deg, l = 8-139 m). The slice's next slope window follows
// the unclipped reach l sin rho, grown by at most kWindowGrowth per step, so that a wedge
// longer than its window is followed within a few steps while one step's degenerate wedge
// cannot send the next march over the whole grid.
void CuttingModel::footprint(const StepSlices& st, const FeeResult& fr, int q, SliceRecord& rec) {
  constexpr double kAtBound = 1e-6;  // relative distance to an end counted as "at the bound"
  const double top = betaUpperBound(rec.rho, std::numbers::pi - (fr.delta_eff + rec.rho + soil_.phi));
  rec.beta_at_bound = !fr.singular && (fr.beta <= kAtBound * top || fr.beta >= (1.0 - kAtBound) * top);
  const bool regular = fr.active && !fr.singular && !rec.beta_at_bound;
  double beta = fr.beta;
  if (regular) {
    regular_beta_.set(rec.index, fr.beta);
  } else {
    const double* last = regular_beta_.find(rec.index);
    beta = last ? *last : 0.25 * std::numbers::pi - 0.5 * soil_.phi;
  }
  beta = std::max(beta, kMinLineBeta);
  const double sin_rho = std::sin(rec.rho);
  double length = std::max(0.0, rec.depth * (std::cos(rec.rho) / sin_rho + 1.0 / std::tan(beta)));
  constexpr double kWindowGrowth = 2.0;  // [-]
  const double march = st.windows[size_t(q)].march;
  // The next window also covers the wedge the velocity was decomposed with (the static
  // wedge by default, cutting.velocity_beta): where v_bw ~ 0 a small change of alpha flips
  // delta' (Eq. 3) and beta between two branches (23 and 55 deg on the dome's far flank);
  // a window following beta alone then alternates with it and feeds the flips back through
  // alpha (period-2 oscillation of the force, docs/slope_estimation.md section 5).
  // The window's base (SliceWindow::base_c) is that of the lower of the two wedges' failure
  // lines, the one with the smaller beta: both leave the tip, so the window holds both.
  double reach = length * sin_rho, base_beta = beta;
  if (fr.active && fr.beta_velocity > 0.0) {
    const double beta_v = std::max(fr.beta_velocity, kMinLineBeta);
    reach = std::max(reach, rec.depth * (std::cos(rec.rho) + sin_rho / std::tan(beta_v)));
    base_beta = std::min(base_beta, beta_v);
  }
  previous_wedge_.set(rec.index, PreviousWedge{std::min(reach, kWindowGrowth * march), rec.rho + base_beta});
  length = std::min(length, march / sin_rho);
  rec.footprint_beta = beta;
  rec.wedge_length = length;
  const SliceGeometry& g = st.geometry[size_t(q)];
  rec.line_a = st.frame.to3D(rec.index, g.intersection);
  rec.line_b = rec.line_a + length * st.frame.dirTo3D(g.slope_dir);
}

}  // namespace terracut
