// The discretised 3D cutting model (paper, "Discretisation of the Model" and "Terrain Slope
// Estimation"): overlap analysis -> slicing -> slope estimation -> one FEE wedge per slice ->
// total force and moment on the tool. Geometry and sign conventions: SPEC sections 3 and 5.
//
// Choices (also in docs/cutting.md):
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
// - Slice force: toolForcePerWidth (SPEC 5) times the slice's width (w_s clipped to the
//   submerged width), mapped to 3D by the slice's (h, u) axes.
// - Buried tool: when the march finds no surface sample in a slice and the soil continues
//   above the tool's top (the highest P_t), the surface is found by probing straight up
//   (probeSurfaceAbove) and L is taken horizontal through that point; the wedge runs from the
//   tip to L, the contact (and the application point) covers the tool only.
// - Means: plain means over the active slices.
#include "cutting/cutting_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "cutting/slicing.h"
#include "cutting/slope_estimation.h"

namespace terracut {

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
/// Smallest beta for the white line's cot beta [rad]: beta is at least this in any wedge the
/// minimiser returns; it only guards an inactive or degenerate result.
constexpr double kMinLineBeta = 1e-3;

// The lowest P_t lags the tool's real edge when the tool moves along its own line (the
// vertices below the edge then lose no volume): walk from that point down the tool line, just
// inside the tool's front face, while the point stays inside the tool (its SDF at the end
// pose), and return how far the edge lies below [m], at most two cells. 0 when the start is
// not inside the tool (a P_t point of an earlier sub-step, or a tool thinner than the offset).
double edgeBelow(const ToolShape& tool, const Pose& pose, const Vec3& start, const Vec3& down,
                 const Vec3& normal, double dx) {
  const double inset = 0.1 * dx;  // just inside the face: the SDF is negative there
  auto inside = [&](double t) {
    return tool.sdf(pose.toLocal(start + t * down - inset * normal), nullptr) < 0.0;
  };
  if (!inside(0.0)) return 0.0;
  const double step = 0.125 * dx, limit = 2.0 * dx;
  double lo = 0.0;
  while (lo + step <= limit && inside(lo + step)) lo += step;
  if (lo + step > limit) return lo;
  double hi = lo + step;
  for (int i = 0; i < 20; ++i) {
    const double mid = 0.5 * (lo + hi);
    (inside(mid) ? lo : hi) = mid;
  }
  return lo;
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

// Where the slice force acts (issue 12): the point `fraction` of the way from the tip to the
// top of the contact segment (FeeResult::lever_fraction), on the slice's mid-plane.
Vec3 applicationPoint(const SlicingFrame& frame, int index, const SliceGeometry& g, double fraction) {
  return frame.to3D(index, g.tip + fraction * (g.contact_top - g.tip));
}

// Centre of slice k's strip clipped to the submerged width, relative to its mid-plane [m]
// (issue 12: the surcharge of an edge slice is collected over the clipped strip).
double stripOffset(const SlicingFrame& frame, int k) {
  const double s_lo = std::max(k * frame.slice_width, frame.width_min);
  const double s_hi = std::min((k + 1) * frame.slice_width, frame.width_max);
  return s_hi > s_lo ? 0.5 * (s_lo + s_hi) - frame.midS(k) : 0.0;
}
}  // namespace

CuttingModel::CuttingModel(const SoilParams& soil, const CuttingConfig& config, const ToolShape& tool)
    : soil_(soil), config_(config), tool_(&tool) {}

CuttingResult CuttingModel::evaluate(const SparseGrid& grid, const CarveResult& carve,
                                     const CuttingStepInput& input) {
  CuttingResult res;
  if (!config_.enabled || carve.removed.empty()) return res;

  // ---- overlap analysis and slicing (SPEC 2, steps 4-5) -------------------------------------
  const auto t_overlap = Clock::now();
  const Vec3 pose_normal = input.pose.dirToWorld(Vec3::UnitZ());
  const Vec3 pose_width = input.pose.dirToWorld(Vec3::UnitX());
  res.plane = fitToolPlane(carve.removed, input.gravity, pose_normal, pose_width);
  Vec3 plane_point = res.plane.point, plane_normal = res.plane.normal;
  if (!res.plane.valid) {
    plane_point = Vec3::Zero();
    for (const RemovedSample& r : carve.removed) plane_point += r.tool_point;
    plane_point /= double(carve.removed.size());
    plane_normal = pose_normal;
  }
  // No point in front of a pushing face (all P_t from vertices carved to air): the fit of
  // edge and back-face points is not the tool plane; the pose normal is.
  if (!refineToolPlane(carve.removed, grid, pose_normal, plane_point, plane_normal)) plane_normal = pose_normal;
  const SlicingFrame frame = makeSlicingFrame(plane_point, plane_normal, input.pose, input.gravity,
                                              config_.slice_width, carve.removed);
  res.plane_point = frame.plane_point;
  res.plane_normal = frame.plane_normal;
  res.width_axis = frame.width_axis;
  res.width_fallback = frame.width_fallback;
  const std::vector<SliceToolPoints> tool_points =
      sliceToolPoints(frame, carve.removed, 0.5 * (config_.slice_width + grid.dx()));
  res.ms_overlap = msSince(t_overlap);

  // ---- slope estimation (SPEC 2, step 6) -----------------------------------------------------
  const auto t_slope = Clock::now();
  SlopeOptions options;
  options.decay = config_.slope_decay;
  options.march = config_.slope_march;
  SlopeEstimator& estimator = estimator_;
  estimator.begin(grid, frame, options);
  estimator.seed(carve.removed);
  const int n = frame.count();
  const Vec2 tool_up2 = frame.dirTo2D(frame.tool_up);
  std::vector<SliceGeometry> geometry(static_cast<size_t>(n));
  res.slices.resize(size_t(n));
  for (int q = 0; q < n; ++q) {
    const int k = frame.index_min + q;
    SliceRecord& rec = res.slices[size_t(q)];
    rec.index = k;
    rec.h_axis = frame.h_axis;
    rec.u_axis = frame.up;
    rec.width = frame.overlapWidth(k);
    rec.strip_offset = stripOffset(frame, k);
    SliceToolPoints tp = tool_points[size_t(q)];
    if (tp.count > 0) {
      // Start at the middle of the slice's overlap with the submerged width, so that a P_t
      // point on the tool's side face still starts inside the tool.
      const double s_lo = std::max(k * frame.slice_width, frame.width_min);
      const double s_hi = std::min((k + 1) * frame.slice_width, frame.width_max);
      const Vec3 start = tp.tip_point + (0.5 * (s_lo + s_hi) - frame.sCoordinate(tp.tip_point)) * frame.width_axis;
      tp.tip_t -= edgeBelow(*tool_, input.pose, start, -frame.tool_up, frame.plane_normal, grid.dx());
    }
    const Vec2 tool_point2 = frame.to2D(k, plane_point);
    rec.tip = frame.to3D(k, tool_point2 + tp.tip_t * tool_up2);
    rec.centre = rec.tip;
    if (tp.count == 0 || !(rec.width > 1e-9 * frame.slice_width)) continue;
    SlopeLine line = estimator.estimate(k);
    rec.samples = line.samples;
    if (line.samples == 0) {
      // Buried tool: no surface is connected to it. Probe upwards from a cell above its top.
      const Vec3 top = frame.to3D(k, tool_point2 + tp.top_t * tool_up2) + grid.dx() * frame.up;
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
    const SliceGeometry g =
        intersectToolLine(line, tool_point2, tool_up2, tp.tip_t, tp.top_t, grid.dx(), options);
    geometry[size_t(q)] = g;
    rec.alpha_raw = g.alpha_raw;
    rec.parallel = g.parallel;
    if (!g.active) continue;
    rec.active = true;
    rec.alpha = g.alpha;
    rec.rho = g.rho;
    rec.depth = g.depth;
    rec.submerged_length = g.contact_length;
    rec.centre = frame.to3D(k, 0.5 * (g.tip + g.contact_top));
    rec.application_point = rec.centre;
  }
  res.cells_evaluated = estimator.cellsEvaluated();
  res.ms_slope = msSince(t_slope);

  // ---- FEE per slice, totals (SPEC 2 step 7, SPEC 5) ----------------------------------------
  const auto t_fee = Clock::now();
  double sum_depth = 0.0, sum_rho = 0.0, sum_alpha = 0.0, sum_delta = 0.0;
  for (int q = 0; q < n; ++q) {
    SliceRecord& rec = res.slices[size_t(q)];
    rec.velocity = sliceVelocity(input.velocity, input.angular_velocity, input.pose.position,
                                 rec.centre, frame.width_axis);
    if (!rec.active) continue;
    WedgeInput in;
    in.alpha = rec.alpha;
    in.rho = rec.rho;
    in.depth = rec.depth;
    applySurcharge(input, rec.index, &in);
    const auto prev = previous_beta_.find(rec.index);
    const double guess = prev != previous_beta_.end() ? prev->second : -1.0;
    FeeResult fr = solveFeeWithVelocity(soil_, in, frame.dirTo2D(rec.velocity), guess, config_.velocity_beta);
    if (input.gate_approach) fr = gateOnApproach(fr, soil_.c1);
    if (fr.active) previous_beta_[rec.index] = fr.beta;
    rec.Q = fr.Q;
    rec.application_point = applicationPoint(frame, rec.index, geometry[size_t(q)], fr.lever_fraction);
    rec.wedge_velocity = fr.v_w * frame.dirTo3D(failurePlaneUp(in.alpha, fr.beta_velocity));
    rec.beta = fr.beta;
    rec.delta_eff = fr.delta_eff;
    rec.v_bw = fr.v_bw;
    rec.singular = fr.singular;
    rec.clamped_negative = fr.clamped_negative;
    rec.force = rec.width * frame.dirTo3D(toolForcePerWidth(fr, in));
    rec.normal = rec.width * fr.normal_per_width;
    rec.tangential = rec.width * fr.tangential_per_width;

    // White line: the wedge's surface segment, from the tool along L, d (cot rho + cot beta).
    const SliceGeometry& g = geometry[size_t(q)];
    const double beta = std::max(fr.beta, kMinLineBeta);
    const double length = std::max(0.0, rec.depth * (1.0 / std::tan(rec.rho) + 1.0 / std::tan(beta)));
    rec.line_a = frame.to3D(rec.index, g.intersection);
    rec.line_b = rec.line_a + length * frame.dirTo3D(g.slope_dir);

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
  res.ms_fee = msSince(t_fee);
  return res;
}

}  // namespace terracut
