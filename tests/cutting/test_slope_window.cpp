// The slope window that follows the wedge (docs/slope_estimation.md): flat ground and a slope
// break, a dome, a deep cut, the shared march against the per-slice march, the grid's boundary
// as unknown ground, bounded wedge footprints and the geometric beta bound.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "cutting/cutting_model.h"
#include "cutting/fee.h"
#include "cutting/cutting_scenario.h"

using namespace terracut;
using namespace terracut::test;

namespace {
constexpr double kDx = 0.05;

bool finiteSlices(const CuttingResult& r) {
  if (!r.force.allFinite() || !r.torque.allFinite() || !std::isfinite(r.normal)) return false;
  for (const SliceRecord& s : r.slices) {
    if (!s.force.allFinite() || !s.line_a.allFinite() || !s.line_b.allFinite() || !std::isfinite(s.beta) ||
        !std::isfinite(s.rho) || !std::isfinite(s.depth) || !std::isfinite(s.wedge_length)) {
      return false;
    }
  }
  return true;
}
}  // namespace

namespace {
/// The slope-break criterion (issue 11): a plate at `rake` [rad], `depth` [m] deep, 4 cm per
/// step towards a ramp of `ramp_deg` rising (up = 1) or falling (up = -1) 1.5 m ahead. In
/// every step whose wedges all end at least 0.2 m short of the break: alpha within 0.5 deg of
/// 0, rho within 0.5 deg of the rake and d within dx/4 of the depth; once every wedge stands
/// on the ramp, alpha within 1.5 deg of the ramp's angle. Returns the steps checked (flat, ramp).
std::pair<int, int> checkSlopeBreak(double rake, double depth, double ramp_deg, double up, double dx = kDx) {
  const double x_break = 1.5, step = 0.04;
  Ramp terrain(x_break, deg(ramp_deg), up);
  PlateCut cut = rampCut(terrain, up, x_break, dx, rake, depth);
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  int flat_steps = 0, ramp_steps = 0;
  for (int n = 0; n < 70; ++n) {
    cut.move(Vec3(step, 0, 0), 1);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    REQUIRE(finiteSlices(r));
    if (r.slices_active == 0) break;  // down the ramp the blade leaves the soil
    const BreakPhase phase = breakPhase(r, x_break, dx);
    for (const SliceRecord& s : r.slices) {
      if (!s.active) continue;
      CAPTURE(n);
      CAPTURE(s.index);
      if (phase.flat) {
        CHECK(std::abs(s.alpha) < deg(0.5));
        CHECK(std::abs(s.rho - rake) < deg(0.5));
        CHECK(std::abs(s.depth - depth) < dx / 4);
      } else if (phase.ramp) {
        CHECK(std::abs(s.alpha - up * deg(ramp_deg)) < deg(1.5));
      }
    }
    flat_steps += phase.flat;
    ramp_steps += phase.ramp;
    if (ramp_steps >= 4) break;
  }
  MESSAGE("rake " << rake * 180.0 / std::numbers::pi << " deg, d " << depth << " m, ramp " << up * ramp_deg << " deg: "
                  << flat_steps << " flat steps, " << ramp_steps << " ramp steps checked");
  return {flat_steps, ramp_steps};
}
}  // namespace

TEST_CASE("flat ground, then a 10/20/30 deg ramp 1.5 m ahead, up and down: flat values until the wedge nears it") {
  for (double ramp_deg : {10.0, 20.0, 30.0}) {
    for (double up : {1.0, -1.0}) {
      CAPTURE(ramp_deg);
      CAPTURE(up);
      const auto [flat_steps, ramp_steps] = checkSlopeBreak(deg(60), 0.25, ramp_deg, up);
      CHECK(flat_steps >= 15);  // the wedge's front reaches x_break - 0.2 m only after ~0.6 m of travel
      CHECK(ramp_steps >= 2);
    }
  }
}

TEST_CASE("a 20 deg blade at dx 0.07 m: the window's margin runs along the ground, not 0.61 m past the wedge") {
  // The margin (3 cells) was measured from the tool plane: along ground at 20 deg to the tool
  // it reached 3 dx / sin rho = 0.61 m beyond the wedge's front, so a ramp 0.2-0.6 m beyond
  // the front entered the line at fading weights and alpha read up to 1.16 deg on flat ground
  // (bench_slope_ramps: 6 of its 36 cases at rake 20 deg, dx 0.07 m). Now 3 dx along L.
  for (double ramp_deg : {20.0, 30.0}) {
    for (double up : {1.0, -1.0}) {
      CAPTURE(ramp_deg);
      CAPTURE(up);
      const int flat_steps = checkSlopeBreak(deg(20), 0.15, ramp_deg, up, 0.07).first;
      CHECK(flat_steps >= 10);
    }
  }
}

TEST_CASE("ground falling parallel to the tool plane beyond the break: the wedge's base keeps it out of the line") {
  // A 30 deg blade towards ground falling at 30 deg: the ramp keeps its distance to the tool
  // plane, so without the wedge's base (SliceWindow::base_c) the whole ramp entered the
  // window once the break did, and alpha was off by 22-29 deg in steps whose wedge still
  // ended 0.2 m short of the break (docs/slope_estimation.md section 1, "The wedge's base").
  // Into ground falling at 20 deg it was 3 deg off: the margin's reach along low ground
  // (3 dx / sin rho, 0.3 m here) let the ramp in at fading weights.
  for (double ramp_deg : {30.0, 20.0}) {
    const double rake_deg = 30.0;
    for (double depth : {0.15, 0.3}) {
      CAPTURE(rake_deg);
      CAPTURE(ramp_deg);
      CAPTURE(depth);
      const int flat_steps = checkSlopeBreak(deg(rake_deg), depth, ramp_deg, -1.0).first;
      CHECK(flat_steps >= 10);
    }
  }
}

TEST_CASE("dome (bulldozer_dome geometry): rho 60 and d 0.25 until the wedge nears the foot, then up and down") {
  // The experiment's dome (centre (4, 1.5), base radius 2 m, height 0.8 m) and blade (60 deg,
  // edge 0.25 m deep, 1 m/s), narrowed to the 2 m of blade (y 0.5..2.5) that meet the dome.
  // Steps of 0.02 m (dt = 0.02 s): at 0.05 m per step the tool-plane fit of the overlap phase
  // tilts by up to 1.2 deg in some steps, which shows in rho but is not the slope estimate.
  const Vec2 centre(4.0, 1.5);
  const double radius = 2.0, rake = deg(60), depth = 0.25, step = 0.02;
  auto dome = makeDomeTerrain(0.0, centre, radius, 0.8);
  PlateCut cut(*dome, Vec3(-1.2, 0.2, -0.6), Vec3(7.6, 2.8, 1.2), kDx, 2.0, 2.5, 0.08);
  cut.place(platePose(rake, Vec3(0, 1.5, -depth)));
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  int checked = 0;
  double rho_max = 0.0, rho_far_min = 10.0;
  for (int n = 0; n < 250; ++n) {  // the tip from x = 0 to 5 m
    cut.move(Vec3(step, 0, 0), 1);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    REQUIRE(finiteSlices(r));
    const double tip_x = cut.pose.position.x();
    for (const SliceRecord& s : r.slices) {
      if (!s.active) continue;
      // The dome's foot nearest this slice's strip, along +x.
      const double dy = std::max(0.0, std::abs(s.centre.y() - centre.y()) - 0.05);
      if (dy >= radius) continue;
      const double foot = centre.x() - std::sqrt(radius * radius - dy * dy);
      const double front = std::max(s.line_a.x(), s.line_b.x());
      CAPTURE(n);
      CAPTURE(s.index);
      if (front < foot - 0.2) {
        CHECK(std::abs(s.rho - rake) < deg(0.5));
        CHECK(std::abs(s.depth - depth) < 0.0125);
        ++checked;
      }
      if (std::abs(s.centre.y() - centre.y()) < 0.1) {
        rho_max = std::max(rho_max, s.rho);
        // The far flank: the tip past the dome's top, the ground ahead falling.
        if (tip_x > centre.x()) rho_far_min = std::min(rho_far_min, s.rho);
      }
    }
  }
  MESSAGE("dome: " << checked << " slice steps on flat ground, centre rho max " << rho_max / deg(1)
          << " deg, far-flank min " << rho_far_min / deg(1) << " deg");
  CHECK(checked > 200);
  CHECK(rho_max > rake + deg(5));       // rho rises on the near flank
  CHECK(rho_far_min < rake - deg(5));   // and falls on the far flank
}

TEST_CASE("deep cut: rho 60 deg, d 1.4 m (wedge about 3.5 m long): 3D force within 3% of width x 2D FEE") {
  const double rake = deg(60), depth = 1.4, width = 1.0;
  PlateCut cut(*makePlaneTerrain(0.0), Vec3(-1.5, -0.7, -1.8), Vec3(4.4, 0.7, 0.45), kDx, width, 2.2, 0.05);
  cut.place(platePose(rake, Vec3(0, 0, -depth)));
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  CuttingResult r;
  for (int n = 0; n < 6; ++n) {  // the window follows the wedge of the previous step
    cut.move(Vec3(0.01, 0, 0), 1);
    r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
  }
  REQUIRE(r.slices_active == 10);
  const WedgeInput in{0.0, rake, depth, 0.0};
  const FeeResult ref = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1.0);
  const double l = depth * (1.0 / std::tan(rake) + 1.0 / std::tan(ref.beta));
  MESSAGE("deep cut: 2D beta " << ref.beta / deg(1) << " deg, wedge length " << l << " m");
  CHECK(l > 3.0);
  for (const SliceRecord& s : r.slices) {
    CAPTURE(s.index);
    CHECK(std::abs(s.rho - rake) < deg(1.0));
    CHECK(std::abs(s.depth - depth) < kDx / 4);
    CHECK(s.window_march > l * std::sin(rake));  // the window covers the wedge
  }
  const Vec2 ref2 = width * toolForcePerWidth(ref, in);
  const Vec3 ref3(ref2.x(), 0.0, ref2.y());
  CHECK((r.force - ref3).norm() < 0.03 * ref3.norm());
}

namespace {
/// A plate `width` [m] wide at `rake` [rad], its tip `depth` [m] below flat ground, in a grid
/// that holds its 2D wedge, with its cutting model (default soil and keys), and that wedge's
/// force times the width, (h, 0, u) [N]: the reference of the flat-ground cuts below
/// (solveFeeWithVelocity, moving forward, delta' = delta). step() moves the plate 1 cm forward
/// and evaluates the model.
struct FlatCut {
  SoilParams soil;
  CuttingConfig cfg;
  std::unique_ptr<PlateCut> cut;
  std::unique_ptr<CuttingModel> model;
  Vec3 reference = Vec3::Zero();
  CuttingResult step() {
    cut->move(Vec3(0.01, 0, 0), 1);
    return model->evaluate(*cut->grid, cut->last, cut->input(Vec3(1, 0, 0)));
  }
};
std::unique_ptr<FlatCut> flatCut(double rake, double depth, double dx, double width) {
  auto f = std::make_unique<FlatCut>();
  const WedgeInput in{0.0, rake, depth, 0.0};
  const FeeResult ref = solveFeeWithVelocity(f->soil, in, Vec2(1, 0), -1.0);
  const double l = depth * (1.0 / std::tan(rake) + 1.0 / std::tan(ref.beta));
  f->cut = std::make_unique<PlateCut>(*makePlaneTerrain(0.0), Vec3(-depth / std::tan(rake) - 1.5, -0.8, -depth - 0.4),
                                      Vec3(std::max(4.4, l + 1.0), 0.8, 0.45), dx, width,
                                      depth / std::sin(rake) + 0.8, 0.05);
  f->cut->place(platePose(rake, Vec3(0, 0, -depth)));
  f->model = std::make_unique<CuttingModel>(f->soil, f->cfg, *f->cut->tool);
  const Vec2 ref2 = width * toolForcePerWidth(ref, in);
  f->reference = Vec3(ref2.x(), 0.0, ref2.y());
  return f;
}
}  // namespace

TEST_CASE("a 30 deg blade 0.8 m deep: no slice loses its seeds to a removed vertex above the ground") {
  // In the sixth step of this cut a vertex a cell above the ground lost volume, and its tool
  // point lay 0.12 m above the lip along the 30 deg tool line. The seeds' floor, a cell below
  // the highest tool point along the tool line, then lay above the lip: slices 0-4 had no seed,
  // no line, and the force fell to half. The floor is now a cell of depth, dx / sin 30, below
  // it (faceFloor). Rakes 30 and 45 deg, 0.3-2 m deep, 8 steps: every slice active in every
  // step, the force of the last within 3 % of width x the 2D FEE.
  for (double rake_deg : {30.0, 45.0}) {
    for (double depth : {0.3, 0.8, 1.4, 2.0}) {
      CAPTURE(rake_deg);
      CAPTURE(depth);
      const auto fc = flatCut(deg(rake_deg), depth, kDx, 1.0);
      CuttingResult r;
      for (int n = 0; n < 8; ++n) {
        CAPTURE(n);
        r = fc->step();
        CHECK(r.slices_active == 10);
      }
      CHECK((r.force - fc->reference).norm() < 0.03 * fc->reference.norm());
    }
  }
}

TEST_CASE("the submerged width at the tool's sides: every step's 3D force within 3 % of width x the 2D FEE") {
  // The P_t extent is as fine as the vertices whose volume changed, and which side columns
  // change moves from step to step: a 1 m plate at 90 deg, 0.8 m deep, read 0.95, 0.90, 1.00,
  // 1.00, 1.00 and 0.95 m in six steps at dx = 0.05 m, and a 45 deg plate at dx = 0.08 m
  // 0.88 m. The width's ends within 1.5 dx of the tool's own sides now move to them
  // (snapWidthToTool). Plates of 1.0, 1.03 and 0.77 m (sides on and off the vertex columns),
  // every step of 8 checked.
  struct Case {
    double dx, rake_deg, depth, width;
  };
  for (const Case& c : {Case{0.05, 90.0, 0.8, 1.0}, Case{0.05, 90.0, 0.8, 1.03}, Case{0.08, 45.0, 0.3, 1.0},
                        Case{0.08, 45.0, 0.8, 1.03}, Case{0.05, 60.0, 0.5, 0.77}}) {
    CAPTURE(c.dx);
    CAPTURE(c.rake_deg);
    CAPTURE(c.depth);
    CAPTURE(c.width);
    const auto fc = flatCut(deg(c.rake_deg), c.depth, c.dx, c.width);
    double worst = 0.0;
    for (int n = 0; n < 8; ++n) {
      CAPTURE(n);
      const CuttingResult r = fc->step();
      double width = 0.0;
      for (const SliceRecord& s : r.slices) width += s.active ? s.width : 0.0;
      CHECK(width == doctest::Approx(c.width).epsilon(1e-9));
      worst = std::max(worst, (r.force - fc->reference).norm() / fc->reference.norm());
    }
    MESSAGE("width " << c.width << " m, dx " << c.dx << ": worst 3D force error " << 100.0 * worst << " %");
    CHECK(worst < 0.03);
  }
}

namespace {
/// The frame of a plate cut's last step (0.1 m slices, gravity -z).
SlicingFrame frameOf(const PlateCut& cut) {
  return makeSlicingFrame(cut.pose.position, cut.pose.dirToWorld(Vec3::UnitZ()), cut.pose, Vec3(0, 0, -9.81), 0.1,
                          cut.last.removed);
}
/// The sample positions of a list of sample ids, sorted (ids differ between estimators).
std::vector<std::array<double, 3>> positionsOf(const SlopeEstimator& est, const std::vector<int>& ids) {
  std::vector<std::array<double, 3>> p;
  for (int id : ids) {
    const Vec3& x = est.sample(id).position;
    p.push_back({x.x(), x.y(), x.z()});
  }
  std::sort(p.begin(), p.end());
  return p;
}
/// Windows that differ from slice to slice, as the wedge window gives them (march <= 0.75 m).
std::vector<SliceWindow> steppedWindows(int count) {
  std::vector<SliceWindow> windows;
  for (int q = 0; q < count; ++q) windows.push_back({0.6 + 0.05 * (q % 4), 0.2 + 0.03 * (q % 3)});
  return windows;
}
}  // namespace

namespace {
/// Ground for the march comparisons: planar ones (every slice's own march reaches the same
/// cells as any shared one) and a dome (a strip's own march can miss cells connected only
/// through a neighbouring strip).
struct MarchScene {
  std::string name;
  std::unique_ptr<Terrain> terrain;
  bool same_everywhere;
};
std::vector<MarchScene> marchScenes(const std::string& dome_name, const Vec2& dome_centre) {
  std::vector<MarchScene> scenes;
  scenes.push_back({"flat", makePlaneTerrain(0.013), true});
  scenes.push_back({"inclined 20 deg", std::make_unique<InclinedPlane>(deg(20), 0.0), true});
  scenes.push_back({dome_name, makeDomeTerrain(0.0, dome_centre, 0.8, 0.5), false});
  return scenes;
}
/// A 0.8 m plate at 60 deg, 0.4 m deep, after 5 steps of 1 cm: its last step's frame and
/// windows that differ from slice to slice (march <= 0.75 m).
struct MarchCase {
  std::unique_ptr<PlateCut> cut;
  SlicingFrame frame;
  std::vector<SliceWindow> windows;
  SlopeOptions options;
};
MarchCase marchCase(const Terrain& terrain) {
  MarchCase m;
  m.cut = std::make_unique<PlateCut>(terrain, Vec3(-1.6, -0.7, -1.0), Vec3(2.2, 0.7, 1.2), kDx, 0.8, 1.6, 0.05);
  m.cut->place(platePose(deg(60), Vec3(0, 0, -0.4)));
  m.cut->move(Vec3(0.05, 0, 0), 5);
  m.frame = frameOf(*m.cut);
  m.windows = steppedWindows(m.frame.count());
  m.options.march = 0.75;
  return m;
}
}  // namespace

TEST_CASE("one shared march equals the per-slice march where both visit the same cells") {
  for (const MarchScene& sc : marchScenes("dome", Vec2(1.0, 0.3))) {
    CAPTURE(sc.name);
    const MarchCase mc = marchCase(*sc.terrain);
    const auto& [owned_cut, f, windows, opt] = mc;
    const PlateCut& cut = *owned_cut;
    SlopeEstimator est(*cut.grid, f, opt);
    est.seed(cut.last.removed);
    est.marchShared(windows, true);
    int equal = 0;
    for (int k = f.index_min; k <= f.index_max; ++k) {
      CAPTURE(k);
      std::vector<int> own;
      const SlopeLine a = est.estimate(k, windows[size_t(k - f.index_min)], &own);
      std::vector<int> shared = est.sharedSamples(k);
      std::sort(own.begin(), own.end());
      std::sort(shared.begin(), shared.end());
      if (sc.same_everywhere) CHECK(own == shared);
      if (own != shared) continue;
      ++equal;
      const SlopeLine b = est.line(k);
      CHECK(a.samples == b.samples);
      CHECK(a.samples > 10);
      CHECK((a.point - b.point).norm() < 1e-12);
      CHECK((a.direction - b.direction).norm() < 1e-12);
      CHECK(std::abs(a.weight_sum - b.weight_sum) < 1e-12 * a.weight_sum);
    }
    MESSAGE(std::string(sc.name) << ": " << equal << " of " << f.count() << " slices visit the same cells");
    CHECK(equal >= f.count() / 2);
  }
}

TEST_CASE("seeding skips the cells a neighbour vertex saw: the same seeds as the list in reverse order") {
  // seed() skips the cells around a removed vertex that its neighbour v - e_a, earlier in the
  // (i, j, k)-ordered list and inside the slice range, has looked at. In reverse order no
  // neighbour comes first, so nothing is skipped: the reference. The halves' ranges cut the
  // list along the width axis (y), where a vertex outside the range must not stand in for
  // its neighbour inside it.
  for (const MarchScene& sc : marchScenes("dome", Vec2(1.0, 0.3))) {
    CAPTURE(sc.name);
    const MarchCase mc = marchCase(*sc.terrain);
    const auto& [owned_cut, f, windows, opt] = mc;
    const PlateCut& cut = *owned_cut;
    const std::vector<RemovedSample>& removed = cut.last.removed;
    const std::vector<RemovedSample> reversed(removed.rbegin(), removed.rend());
    const int k_split = f.index_min + f.count() / 2;
    const std::array<std::array<int, 2>, 3> ranges{{{f.index_min, f.index_max}, {f.index_min, k_split - 1}, {k_split, f.index_max}}};
    SlopeEstimator est(*cut.grid, f, opt);
    for (const auto& [k_lo, k_hi] : ranges) {
      CAPTURE(k_lo);
      est.begin(*cut.grid, f, opt);  // a new step on the same grid: the same cell ids
      est.seed(removed, k_lo, k_hi);
      std::vector<int> forward = est.seedCells();
      est.begin(*cut.grid, f, opt);
      est.seed(reversed, k_lo, k_hi);
      std::vector<int> backward = est.seedCells();
      CHECK(forward.size() > 50);
      std::sort(forward.begin(), forward.end());
      std::sort(backward.begin(), backward.end());
      CHECK(forward == backward);
    }
  }
}

TEST_CASE("the two lanes' half marches equal the per-slice march where they visit the same cells") {
  // The slope phase splits the frame at k_split (CuttingModel::splitIndex; here the middle
  // slice) and marches each half with an estimator of its own (cutting_model.cpp slopePhase);
  // each half seeds only from the vertices near its strips. On planar ground every slice's
  // samples must be its own march's.
  for (const MarchScene& sc : marchScenes("dome across the split", Vec2(1.0, 0.0))) {
    CAPTURE(sc.name);
    const MarchCase mc = marchCase(*sc.terrain);
    const auto& [owned_cut, f, windows, opt] = mc;
    const PlateCut& cut = *owned_cut;
    const int k_split = f.index_min + f.count() / 2;
    REQUIRE(k_split > f.index_min);
    SlopeEstimator whole(*cut.grid, f, opt), low(*cut.grid, f, opt), high(*cut.grid, f, opt);
    whole.seed(cut.last.removed);
    low.seed(cut.last.removed, f.index_min, k_split - 1);
    high.seed(cut.last.removed, k_split, f.index_max);
    CHECK(low.seedCount() < whole.seedCount());  // the halves skip the other half's vertices
    CHECK(high.seedCount() < whole.seedCount());
    low.marchShared(windows, true, f.index_min, k_split - 1);
    high.marchShared(windows, true, k_split, f.index_max);
    int equal = 0;
    for (int k = f.index_min; k <= f.index_max; ++k) {
      CAPTURE(k);
      SlopeEstimator& half = k < k_split ? low : high;
      std::vector<int> own;
      const SlopeLine a = whole.estimate(k, windows[size_t(k - f.index_min)], &own);
      const std::vector<std::array<double, 3>> p_own = positionsOf(whole, own),
                                               p_half = positionsOf(half, half.sharedSamples(k));
      if (sc.same_everywhere) CHECK(p_own == p_half);
      if (p_own != p_half) continue;
      ++equal;
      const SlopeLine b = half.line(k);
      CHECK(a.samples == b.samples);
      CHECK(a.samples > 10);
      CHECK((a.point - b.point).norm() < 1e-12);
      CHECK((a.direction - b.direction).norm() < 1e-12);
    }
    MESSAGE(std::string(sc.name) << ": " << equal << " of " << f.count() << " slices visit the same cells");
    CHECK(equal >= f.count() / 2);
  }
}

TEST_CASE("with the wedge's base: the shared march and the two lanes equal the per-slice march, and the base leaves samples out") {
  // The windows of marchCase with a base on every other slice (SliceWindow::base_c: a wedge
  // with rho + beta = 120 deg from the slice's tip, which on the flat ground crosses the
  // surface 0.4 m in front of the tool plane, inside the 0.6-0.75 m march) and a fade on every
  // third; the per-slice march (estimate) is the reference for both the whole frame's march
  // and the two halves'. Where the line stays below the ground within the march (the slice's
  // strip rising on the dome) the base leaves no sample out.
  for (const MarchScene& sc : marchScenes("dome", Vec2(1.0, 0.3))) {
    CAPTURE(sc.name);
    const MarchCase mc = marchCase(*sc.terrain);
    const PlateCut& cut = *mc.cut;
    const SlicingFrame& f = mc.frame;
    const std::vector<SliceToolPoints> tps = sliceToolPoints(f, cut.last.removed);
    std::vector<SliceWindow> windows = mc.windows;
    for (int q = 0; q < f.count(); ++q) {
      if (q % 3 == 0) windows[size_t(q)].fade = 0.1;
      if (q % 2 == 0 && tps[size_t(q)].count > 0) setWedgeBase(windows[size_t(q)], tps[size_t(q)].tip_t, deg(120));
    }
    const int k_split = f.index_min + f.count() / 2;
    SlopeEstimator whole(*cut.grid, f, mc.options), low(*cut.grid, f, mc.options), high(*cut.grid, f, mc.options),
        unbounded(*cut.grid, f, mc.options);
    whole.seed(cut.last.removed);
    whole.marchShared(windows, true);
    low.seed(cut.last.removed, f.index_min, k_split - 1);
    low.marchShared(windows, true, f.index_min, k_split - 1);
    high.seed(cut.last.removed, k_split, f.index_max);
    high.marchShared(windows, true, k_split, f.index_max);
    unbounded.seed(cut.last.removed);
    int equal = 0, cut_by_base = 0;
    for (int k = f.index_min; k <= f.index_max; ++k) {
      CAPTURE(k);
      const SliceWindow& window = windows[size_t(k - f.index_min)];
      std::vector<int> own;
      const SlopeLine a = whole.estimate(k, window, &own);
      SliceWindow no_base = window;
      no_base.base_c = -std::numeric_limits<double>::infinity();
      const SlopeLine c = unbounded.estimate(k, no_base);
      if (window.base_c > -std::numeric_limits<double>::infinity()) {
        CHECK(a.samples <= c.samples);  // beyond the front the terrain may fall below the base
        cut_by_base += a.samples < c.samples;
      } else {
        CHECK(a.samples == c.samples);
      }
      const std::vector<std::array<double, 3>> p_own = positionsOf(whole, own);
      for (SlopeEstimator* shared : {&whole, k < k_split ? &low : &high}) {
        const std::vector<std::array<double, 3>> p_shared = positionsOf(*shared, shared->sharedSamples(k));
        if (sc.same_everywhere) CHECK(p_own == p_shared);
        if (p_own != p_shared) continue;
        ++equal;
        const SlopeLine b = shared->line(k);
        CHECK(a.samples == b.samples);
        CHECK(a.samples > 10);
        CHECK((a.point - b.point).norm() < 1e-12);
        CHECK((a.direction - b.direction).norm() < 1e-12);
        CHECK(std::abs(a.weight_sum - b.weight_sum) < 1e-12 * a.weight_sum);
      }
    }
    MESSAGE(std::string(sc.name) << ": " << equal << " of " << 2 * f.count() << " shared lines equal, " << cut_by_base
                                 << " slices lose samples to the base");
    CHECK(equal >= f.count());
    CHECK(cut_by_base >= 2);
  }
}

TEST_CASE("setWedgeBase: the failure line from the tip through the wedge's front, its normal into the wedge") {
  // In the tool's (D, t) coordinates the wedge is the triangle tip T = (0, t_tip),
  // L x tool line X = (0, t_tip + d / sin rho), front F = X + l (sin rho, -cos rho) with
  // l = d (cot rho + cot beta) (docs/model.md section 3): T and F on the line, X above it.
  for (double rho_deg : {40.0, 60.0, 90.0, 120.0}) {
    for (double beta_deg : {10.0, 30.0, 50.0}) {
      if (rho_deg + beta_deg >= 180.0) continue;
      CAPTURE(rho_deg);
      CAPTURE(beta_deg);
      const double rho = deg(rho_deg), beta = deg(beta_deg), d = 0.3, t_tip = -0.17;
      SliceWindow w;
      setWedgeBase(w, t_tip, rho + beta);
      const double l = d * (std::cos(rho) / std::sin(rho) + std::cos(beta) / std::sin(beta));
      const Vec2 T(0.0, t_tip), X(0.0, t_tip + d / std::sin(rho)), F = X + l * Vec2(std::sin(rho), -std::cos(rho));
      auto above = [&](const Vec2& p) { return w.base_cos * p.x() + w.base_sin * p.y() - w.base_c; };
      CHECK(std::abs(above(T)) < 1e-12);
      CHECK(std::abs(above(F)) < 1e-12);
      CHECK(above(X) > 0.0);
      CHECK(std::hypot(w.base_cos, w.base_sin) == doctest::Approx(1.0).epsilon(1e-14));
    }
  }
  SliceWindow none;
  setWedgeBase(none, 0.0, std::numbers::pi);  // no triangle: no bound
  CHECK(none.base_c == -std::numeric_limits<double>::infinity());
}

TEST_CASE("the march starts at the lip and does not go down the carved face: the whole face's samples, fewer cells") {
  // The slope phase seeds only from the cells within a cell below each slice's highest P_t
  // (faceFloor) and does not step down the tool line between cells of the face band whose
  // surface faces the tool (docs/slope_estimation.md section 2, "The face below the lip").
  // The reference seeds from every removed vertex and marches the whole face, as before.
  // Plates 1.4 m deep (0.87 m at 30 deg) at rakes 30, 60, 90, 100 and 120 deg (the last two
  // lean over the soil, so a step down their face moves away from it), on flat ground and on
  // ground falling at 30 deg (the free surface at the lip goes down the tool line, and the
  // march must follow it).
  struct Ground {
    std::string name;
    std::unique_ptr<Terrain> terrain;
    double height;  ///< of the ground at x = 0 [m]
  };
  std::vector<Ground> grounds;
  grounds.push_back({"flat", makePlaneTerrain(0.013), 0.013});
  grounds.push_back({"falling 30 deg", std::make_unique<Ramp>(-2.5, deg(30), -1.0), -2.5 * std::tan(deg(30))});
  for (const Ground& g : grounds) {
    for (const double rake_deg : {30.0, 60.0, 90.0, 100.0, 120.0}) {
      if (g.height < 0.0 && rake_deg < 45.0) continue;  // a plate along the falling ground: no wedge
      CAPTURE(g.name);
      CAPTURE(rake_deg);
      PlateCut cut(*g.terrain, Vec3(-1.8, -0.5, g.height - 2.0), Vec3(2.2, 0.5, g.height + 1.0), kDx, 0.6, 2.4, 0.05);
      // The plate's top out of the ground, and the lip (depth / tan(rake) behind the edge)
      // inside the grid.
      double depth = std::min(1.4, 0.8 * 2.4 * std::sin(deg(rake_deg)));
      if (rake_deg < 90.0) depth = std::min(depth, 1.5 * std::tan(deg(rake_deg)));
      cut.place(platePose(deg(rake_deg), Vec3(0, 0, g.height - depth)));
      cut.move(Vec3(0.05, 0, 0), 5);
      const SlicingFrame f = frameOf(cut);
      const std::vector<SliceToolPoints> tp = sliceToolPoints(f, cut.last.removed);
      std::vector<SliceWindow> windows(size_t(f.count()), SliceWindow{1.0, 0.3});
      SlopeOptions opt;
      opt.march = 1.0;
      SlopeEstimator whole(*cut.grid, f, opt), lip(*cut.grid, f, opt);
      whole.setWholeFace(true);
      whole.begin(*cut.grid, f, opt);
      whole.seed(cut.last.removed);
      whole.marchShared(windows, true);
      for (int q = 0; q < f.count(); ++q) windows[size_t(q)].face_floor = faceFloor(tp[size_t(q)], kDx);
      lip.seed(cut.last.removed, f.index_min, f.index_max, windows);
      lip.marchShared(windows, true);
      MESSAGE(g.name << ", rake " << rake_deg << " deg: seeds " << whole.seedCount() << " -> " << lip.seedCount()
                     << ", cells " << whole.cellsEvaluated() << " -> " << lip.cellsEvaluated());
      CHECK(lip.seedCount() * 4 < whole.seedCount());
      CHECK(lip.cellsEvaluated() * 10 < whole.cellsEvaluated() * 7);
      for (int k = f.index_min; k <= f.index_max; ++k) {
        CAPTURE(k);
        const std::vector<std::array<double, 3>> p_whole = positionsOf(whole, whole.sharedSamples(k)),
                                                 p_lip = positionsOf(lip, lip.sharedSamples(k));
        CHECK(p_whole.size() > 20);
        CHECK(p_whole == p_lip);
        const SlopeLine a = whole.line(k), b = lip.line(k);
        CHECK((a.point - b.point).norm() < 1e-12);
        CHECK((a.direction - b.direction).norm() < 1e-12);
      }
    }
  }
}

TEST_CASE("the cell cache across steps, its recycled pages included, changes no line") {
  // An estimator kept across steps (cached cells; idle pages given to new blocks) against one
  // whose cache is dropped before every step: lines must be bit-identical. The plate cuts 1.2 m
  // forward over a dome (the grid changes under the march every step; pages behind it fall
  // idle and are recycled), then turns 180 deg about the vertical in 4 deg steps, so that its
  // march sweeps back over the blocks whose pages were recycled, reached through the
  // neighbour links of live pages.
  auto terrain = makeDomeTerrain(0.0, Vec2(1.6, 0.2), 0.9, 0.4);
  PlateCut cut(*terrain, Vec3(-2.4, -2.4, -1.0), Vec3(3.6, 2.4, 1.2), kDx, 1.0, 1.6, 0.05);
  cut.place(platePose(deg(60), Vec3(0, 0, -0.3)));
  SlopeOptions opt;
  opt.march = 1.0;
  SlopeEstimator kept, fresh;
  int compared = 0;
  for (int n = 0; n < 105; ++n) {
    if (n < 60) cut.move(Vec3(0.02, 0, 0), 1);
    else cut.move(Vec3::Zero(), 1, Quat(Eigen::AngleAxisd(deg(4), Vec3::UnitZ())));
    if (cut.last.removed.empty()) continue;
    const SlicingFrame f = frameOf(cut);
    const std::vector<SliceWindow> windows(size_t(f.count()), SliceWindow{opt.march, 0.3});
    kept.begin(*cut.grid, f, opt);
    fresh.clearCache();
    fresh.begin(*cut.grid, f, opt);
    for (SlopeEstimator* e : {&kept, &fresh}) {
      e->seed(cut.last.removed);
      e->marchShared(windows);
    }
    for (int k = f.index_min; k <= f.index_max; ++k) {
      CAPTURE(n);
      CAPTURE(k);
      const SlopeLine a = kept.line(k), b = fresh.line(k);
      REQUIRE(a.samples == b.samples);
      CHECK(a.point == b.point);
      CHECK(a.direction == b.direction);
      CHECK(a.weight_sum == b.weight_sum);
      compared += a.samples > 0;
    }
  }
  MESSAGE("lines compared: " << compared << "; pages " << kept.pageCount() << ", recycled " << kept.pagesRecycled());
  CHECK(compared > 500);
  CHECK(kept.pagesRecycled() > 0);  // the march left pages behind and they were reused
}

TEST_CASE("samples that coincide in (h, u) are one point: a horizontal line, not round-off's 45 deg") {
  // One column of cells across the strip (the last before the grid's boundary): equal (h, u).
  LineAccumulator acc;
  for (int q = 0; q < 3; ++q) acc.add(Vec2(1.125, 0.013), Vec2(0, 1), 0.4);
  const SlopeLine l = fitSlopeLine(acc);
  CHECK(l.samples == 3);
  CHECK(l.alpha == 0.0);
  CHECK((l.point - Vec2(1.125, 0.013)).norm() < 1e-15);
  // Two samples one cell apart are a line.
  LineAccumulator two;
  two.add(Vec2(1.1, 0.0), Vec2(0, 1), 0.4);
  two.add(Vec2(1.15, 0.05), Vec2(0, 1), 0.3);
  CHECK(fitSlopeLine(two).alpha == doctest::Approx(std::atan2(0.05, 0.05)).scale(0).epsilon(1e-12));
}

TEST_CASE("the grid's boundary is unknown ground: no slope, no spike when the blade reaches the grid's end") {
  // Flat ground; the grid ends 1.2 m ahead of the blade's start. The blade runs into the end.
  for (double dx : {0.1, 0.05}) {
    CAPTURE(dx);
    PlateCut cut(*makePlaneTerrain(0.0), Vec3(-1.0, -0.7, -0.7), Vec3(1.2, 0.7, 0.5), dx, 1.0, 1.0, 0.05);
    cut.place(platePose(deg(60), Vec3(0, 0, -0.25)));
    SoilParams soil;
    CuttingConfig cfg;
    CuttingModel model(soil, cfg, *cut.tool);
    double steady = 0.0, peak = 0.0;
    int singular = 0;
    for (int n = 0; n < 40; ++n) {
      cut.move(Vec3(0.04, 0, 0), 1);
      const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
      REQUIRE(finiteSlices(r));
      if (n == 2) steady = r.normal;
      peak = std::max(peak, r.normal);
      singular += r.slices_singular;
      for (const SliceRecord& s : r.slices) {
        if (!s.active) continue;
        CAPTURE(n);
        CAPTURE(s.index);
        CHECK(std::abs(s.alpha) < deg(1.0));
        CHECK(std::abs(s.rho - deg(60)) < deg(1.0));
      }
    }
    MESSAGE("grid end, dx " << dx << ": steady normal " << steady << " N, peak " << peak << " N");
    REQUIRE(steady > 0.0);
    CHECK(singular == 0);
    CHECK(peak < 1.1 * steady);
  }
}

TEST_CASE("singular and near-singular slices: bounded footprints, no NaN, force continuous into the cap") {
  // A cliff 0.3 m ahead (alpha clamped at 80 deg: singular), and flat cuts whose rake runs
  // through delta + rho + phi = pi (125 deg for the default soil).
  SoilParams soil;
  {
    Cliff cliff(0.3, 1.0);
    PlateCut cut(cliff, Vec3(-1.8, -0.5, -1.0), Vec3(1.2, 0.5, 1.2), kDx, 0.6, 2.5, 0.05);
    cut.place(platePose(deg(60), Vec3(0.38, 0, -0.5)));
    cut.move(Vec3(0.04, 0, 0), 4);
    CuttingConfig cfg;
    CuttingModel model(soil, cfg, *cut.tool);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    CHECK(finiteSlices(r));
    int singular = 0;
    for (const SliceRecord& s : r.slices) {
      if (!s.active) continue;
      if (!(s.singular || s.beta_at_bound)) continue;
      ++singular;
      CHECK(s.wedge_length * std::sin(s.rho) <= s.window_march * (1.0 + 1e-12));
    }
    CHECK(singular == r.slices_active);
    CHECK(singular > 0);
  }
  // Every mode of the velocity decomposition (cutting.velocity_beta). Under "static" the
  // normal force per width fell from 228 to 146 kN/m between rho 122 and 124 deg (and to
  // ~11 kN/m past 125 deg) while the static wedge, singular there, gave the decomposition its
  // beta; fee.cpp now takes the fixed point where the static wedge is singular
  // (docs/wedge_physics.md "Static decomposition at the pole").
  for (VelocityBeta mode : {VelocityBeta::Static, VelocityBeta::Previous, VelocityBeta::FixedPoint}) {
    CAPTURE(velocityBetaName(mode));
    double previous[2] = {0.0, 0.0};  // per pass
    for (double rake_deg = 112.0; rake_deg <= 132.0; rake_deg += 2.0) {
      CAPTURE(rake_deg);
      PlateCut cut(*makePlaneTerrain(0.0), Vec3(-1.0, -0.6, -0.8), Vec3(1.6, 0.6, 0.5), kDx, 0.8, 0.9, 0.05);
      cut.place(platePose(deg(rake_deg), Vec3(0, 0, -0.25)));
      cut.move(Vec3(0.04, 0, 0), 2);
      CuttingConfig cfg;
      cfg.velocity_beta = mode;
      CuttingModel model(soil, cfg, *cut.tool);
      // Two evaluations of the same step: the second has each slice's previous beta (the
      // history "previous" decomposes with); the first has none.
      for (int pass = 0; pass < 2; ++pass) {
        CAPTURE(pass);
        const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
        REQUIRE(finiteSlices(r));
        REQUIRE(r.slices_active > 0);
        for (const SliceRecord& s : r.slices) {
          if (!s.active) continue;
          if (s.singular || s.beta_at_bound) CHECK(s.wedge_length * std::sin(s.rho) <= s.window_march * (1.0 + 1e-12));
          CHECK(s.footprint_beta > 0.0);
          CHECK(s.footprint_beta < std::numbers::pi - s.rho);
        }
        // F = min(F_fee, F_sing) rises monotonically into the cap: the normal force per unit
        // submerged width never falls and never exceeds the cap (k_sing d / nominal_depth).
        double width = 0.0, depth = 0.0;
        for (const SliceRecord& s : r.slices) {
          if (s.active) {
            width += s.width;
            depth += s.width * s.depth;
          }
        }
        const double per_width = r.normal / width;
        CHECK(per_width <= soil.k_sing * (depth / width) / soil.nominal_depth * (1.0 + 1e-9));
        CHECK(per_width >= 0.97 * previous[pass]);
        previous[pass] = per_width;
      }
    }
  }
}

TEST_CASE("beta bound pi - rho: delta > phi with delta' < 0 (phi 20, delta 30, rho 50 deg): delta' bounded at -phi, a positive force") {
  SoilParams soil;
  soil.phi = deg(20);
  soil.delta = deg(30);
  const WedgeInput in{0.0, deg(50), 0.5, 0.0};
  // v_bw . i_b = +1 m/s: tanh(-c1 b) = -1, so Eq. 3 alone gives delta' = -delta = -30 deg, where
  // pi - (delta'+rho+phi) = 140 deg exceeds pi - rho = 130 deg. The blade's friction is bounded
  // by the soil's (docs/model.md section 5): delta' = -phi, and both bounds are 130 deg.
  for (double c : {0.0, 5000.0}) {
    CAPTURE(c);
    soil.c = c;
    const FeeResult r = solveFee(soil, in, 1.0);
    CHECK(r.delta_eff == -soil.phi);
    CHECK(std::isfinite(r.force_per_width));
    CHECK(r.beta > 0.0);
    CHECK(r.beta < std::numbers::pi - in.rho);
    CHECK_FALSE(r.clamped_negative);
    CHECK_FALSE(r.singular);
    CHECK(r.force_per_width > 0.0);
    if (c == 0.0) {
      // Cohesionless: F(beta) falls towards beta = pi - rho, where cot rho + cot beta and
      // D = sin(pi - rho - beta) vanish together: N_gamma -> sin(alpha + phi + beta) /
      // (2 sin rho sin beta) = sin(rho - phi) / (2 sin^2 rho), so F -> gamma d^2 sin 30 /
      // (2 sin^2 50) = 1880.67 N/m (a brute-force scan of Eq. 2a over 2 10^5 betas agrees).
      const double limit = soil.gamma * in.depth * in.depth * std::sin(in.rho - soil.phi) /
                           (2.0 * std::sin(in.rho) * std::sin(in.rho));
      CHECK(r.force_per_width == doctest::Approx(limit).epsilon(1e-6));
    }
  }
}

TEST_CASE("delta' through -phi: the force is continuous (delta 30 > phi 20 deg, rho 50 deg)") {
  // Eq. 3's delta' = tanh(-c1 b) delta crosses -phi at tanh = -2/3. Unbounded, F fell there from
  // 1.88 kN/m to about 0: below -phi the wedge's geometric bound pi - rho comes before Eq. 2's
  // pole and the minimum is a sliver of no weight. Bounded, F is continuous, with a square-root
  // cusp at the bound: F - F(-phi) = 0.25 sqrt(eps / 1 deg) F(-phi) for delta' = -phi + eps
  // (measured: 2.6 %, 0.26 %, 0.026 % at eps = 1e-2, 1e-4, 1e-6 deg).
  SoilParams soil;
  soil.phi = deg(20);
  soil.delta = deg(30);
  const WedgeInput in{0.0, deg(50), 0.5, 0.0};
  auto atDelta = [&](double delta_eff) {  // the wedge whose Eq. 3 gives delta_eff before the bound
    const double b = -std::atanh(delta_eff / soil.delta) / soil.c1;  // [m/s]
    return solveFee(soil, in, b);
  };
  const FeeResult at_bound = solveFee(soil, in, 1.0);
  CHECK(at_bound.delta_eff == -soil.phi);
  CHECK(at_bound.force_per_width > 0.0);
  for (double eps_deg : {1e-2, 1e-4, 1e-6}) {
    CAPTURE(eps_deg);
    const FeeResult above = atDelta(-soil.phi + deg(eps_deg));
    const FeeResult below = atDelta(-soil.phi - deg(eps_deg));
    CHECK(above.delta_eff > -soil.phi);
    CHECK(below.delta_eff == -soil.phi);
    CHECK(below.force_per_width == at_bound.force_per_width);
    CHECK(above.force_per_width >= below.force_per_width);
    CHECK(above.force_per_width - below.force_per_width <= 0.5 * std::sqrt(eps_deg) * below.force_per_width);
  }
}

TEST_CASE("a plate plunging 0.4 m in one step: the FEE's regular wedge outgrows its window, the footprint is clipped to it") {
  // Flat ground, 60 deg plate at 0.05 m, one horizontal step (the slice windows then follow a
  // 0.05 m wedge: march 0.31 m), then one step of 0.6 m forward and 0.4 m down (the front face
  // still leads): the FEE's wedge at 0.45 m depth reaches ~0.96 m, beyond the window. The wedge used for the
  // white line, the spawn line and the surcharge strip must stay within the window
  // (docs/slope_estimation.md section 3); the next window grows at most 2x plus its margin.
  SoilParams soil;
  PlateCut cut(*makePlaneTerrain(0.013), Vec3(-1.5, -0.7, -1.2), Vec3(2.5, 0.7, 0.45), kDx, 1.0, 1.6, 0.05);
  cut.place(platePose(deg(60), Vec3(0, 0, 0.013 - 0.05)));
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  cut.move(Vec3(0.01, 0, 0), 1);
  const CuttingResult first = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
  REQUIRE(first.slices_active > 0);
  double first_march = 0.0;
  for (const SliceRecord& s : first.slices) first_march = std::max(first_march, s.window_march);
  cut.move(Vec3(0.6, 0, -0.4), 1);
  const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
  REQUIRE(finiteSlices(r));
  REQUIRE(r.slices_active > 0);
  int beyond = 0;
  for (const SliceRecord& s : r.slices) {
    if (!s.active) continue;
    CAPTURE(s.index);
    const double sin_rho = std::sin(s.rho);
    CHECK(std::abs(s.depth - 0.45) < kDx / 4);
    CHECK(s.window_march <= 2.0 * first_march + cfg.slope_margin * kDx + 1e-12);
    CHECK(s.wedge_length * sin_rho <= s.window_march * (1.0 + 1e-12));
    const double l_fee = s.depth * (std::cos(s.rho) / sin_rho + 1.0 / std::tan(s.beta));
    if (!s.singular && !s.beta_at_bound && l_fee * sin_rho > s.window_march) ++beyond;
  }
  MESSAGE(beyond << " of " << r.slices_active << " regular wedges beyond their window (first march " << first_march
                 << " m)");
  CHECK(beyond == r.slices_active);
}

TEST_CASE("a flank falling at nearly phi: footprints stay within their window, the window grows at most 2x per step, alpha follows the ground without oscillating") {
  // Flat ground, then a ramp falling at 33 deg (phi = 35 deg) 0.8 m ahead: on the ramp
  // alpha + phi is 2 deg, Eq. 2's weight term stays finite as beta -> 0, the static wedge's
  // minimum moves to small beta (a wedge tens of metres long over ground the window never
  // saw), and v_bw passes through 0, where Eq. 3 flips delta' and beta between branches.
  // Before the window also covered the decomposition's wedge and the sample weights had
  // continuous edges, the window followed each flip and alpha oscillated with period 2 on
  // the ramp's edge (-22.8, -14.8, -24.8, -20.6, -30.0 deg in slice 2).
  SoilParams soil;
  Ramp terrain(0.8, deg(33), -1.0);
  PlateCut cut(terrain, Vec3(-1.0, -0.5, -2.6), Vec3(3.2, 0.5, 0.5), kDx, 0.6, 1.4, 0.05);
  cut.place(platePose(deg(60), Vec3(0, 0, -0.25)));
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  std::vector<double> last_march(64, -1.0);
  std::vector<std::array<double, 2>> alphas(64, {std::nan(""), std::nan("")});  // n-2, n-1
  int beyond = 0, checked = 0, curvature_checked = 0;
  for (int n = 0; n < 45; ++n) {
    cut.move(Vec3(0.04, 0, 0), 1);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    REQUIRE(finiteSlices(r));
    std::vector<double> march(64, -1.0);
    for (const SliceRecord& s : r.slices) {
      if (!s.active) continue;
      CAPTURE(n);
      CAPTURE(s.index);
      const double sin_rho = std::sin(s.rho);
      // The footprint never leaves the window...
      CHECK(s.wedge_length * sin_rho <= s.window_march * (1.0 + 1e-12));
      // ... while the FEE's own wedge may (count those steps: the scene must exercise it).
      const double l_fee = s.depth * (std::cos(s.rho) / sin_rho + 1.0 / std::tan(s.beta));
      if (!s.singular && !s.beta_at_bound && l_fee * sin_rho > s.window_march) ++beyond;
      // The next window follows at most twice this one's march, plus its margin.
      const size_t slot = size_t(s.index + 32);
      REQUIRE(slot < march.size());
      if (last_march[slot] > 0.0) CHECK(s.window_march <= 2.0 * last_march[slot] + cfg.slope_margin * kDx + 1e-12);
      march[slot] = s.window_march;
      // alpha turns from 0 to -33 deg over about 8 steps (0.32 m of travel): its second
      // difference stays near 1 deg per step^2; the oscillation was 10-18 deg.
      std::array<double, 2>& a = alphas[slot];
      if (!std::isnan(a[0]) && !std::isnan(a[1])) {
        CHECK(std::abs(s.alpha - 2.0 * a[1] + a[0]) < deg(2));
        ++curvature_checked;
      }
      a = {a[1], s.alpha};
      ++checked;
    }
    last_march = march;
    for (size_t q = 0; q < march.size(); ++q) {
      if (march[q] < 0.0) alphas[q] = {std::nan(""), std::nan("")};  // inactive: restart
    }
  }
  // The window covers the static wedge too, which is the longer one on this ramp: the FEE's
  // wedge stays inside it (the footprint clip itself is checked by the singular cases).
  MESSAGE(checked << " slice-steps, " << beyond << " with the FEE's wedge beyond the window, "
                  << curvature_checked << " alpha curvatures checked");
  CHECK(checked > 100);
  CHECK(curvature_checked > 80);
}


TEST_CASE("the march through face neighbours reaches the cells of the march through all 18 edge-sharing neighbours") {
  // docs/slope_estimation.md section 2: exact for one slice's own march (its region is convex);
  // the shared march's region is a union of the slices' windows, a staircase where neighbouring
  // windows differ, whose corners may hold a diagonal-only cell: counted, not assumed away.
  std::vector<std::pair<std::string, std::unique_ptr<Terrain>>> scenes;
  scenes.emplace_back("flat", makePlaneTerrain(0.013));
  scenes.emplace_back("inclined 20 deg", std::make_unique<InclinedPlane>(deg(20), 0.0));
  scenes.emplace_back("dome", makeDomeTerrain(0.0, Vec2(1.0, 0.3), 0.8, 0.5));
  for (const auto& [name, terrain] : scenes) {
    CAPTURE(name);
    PlateCut cut(*terrain, Vec3(-1.6, -0.7, -1.0), Vec3(2.2, 0.7, 1.2), kDx, 0.8, 1.6, 0.05);
    // A yawed blade: the width axis is not a grid axis, so strips cut the cells diagonally.
    Pose pose = platePose(deg(60), Vec3(0, 0, -0.4));
    pose.rotation = Quat(Eigen::AngleAxisd(deg(25), Vec3::UnitZ())) * pose.rotation;
    cut.place(pose);
    cut.move(Vec3(0.05, 0, 0), 5);
    const SlicingFrame f = frameOf(cut);
    const std::vector<SliceWindow> windows = steppedWindows(f.count());
    SlopeOptions opt;
    opt.march = 0.75;
    SlopeEstimator faces, all;
    all.setAllEdgeNeighbours(true);
    faces.begin(*cut.grid, f, opt);
    all.begin(*cut.grid, f, opt);
    faces.seed(cut.last.removed);
    all.seed(cut.last.removed);
    int own_equal = 0, shared_equal = 0;
    for (int k = f.index_min; k <= f.index_max; ++k) {
      CAPTURE(k);
      std::vector<int> a, b;
      faces.estimate(k, windows[size_t(k - f.index_min)], &a);
      all.estimate(k, windows[size_t(k - f.index_min)], &b);
      CHECK(a.size() > 10);
      CHECK(positionsOf(faces, a) == positionsOf(all, b));
      own_equal += positionsOf(faces, a) == positionsOf(all, b);
    }
    faces.marchShared(windows, true);
    all.marchShared(windows, true);
    for (int k = f.index_min; k <= f.index_max; ++k) {
      shared_equal += positionsOf(faces, faces.sharedSamples(k)) == positionsOf(all, all.sharedSamples(k));
    }
    MESSAGE(name << ": own marches equal in " << own_equal << " of " << f.count() << " slices, shared in "
                 << shared_equal);
    // Measured equal in every slice of these scenes; a staircase corner would show here.
    CHECK(shared_equal == f.count());
  }
}

TEST_CASE("balancedSplit: the halves' costs balanced, the previous split kept within a tenth of the total") {
  // Equal costs: the middle. Slices -5..4, split 0: 5 against 5.
  CHECK(balancedSplit(std::vector<double>(10, 1.0), -5, std::numeric_limits<int>::min()) == 0);
  // One heavy slice first (10 + nine of 1, total 19): the second half starts right after it
  // (10 against 9); the middle (q = 5) would give 14 against 5.
  std::vector<double> heavy(10, 1.0);
  heavy[0] = 10.0;
  CHECK(balancedSplit(heavy, 3, std::numeric_limits<int>::min()) == 4);
  // Hysteresis, 20 slices of 1 (total 20, a tenth is 2; the best split q = 10 balances exactly):
  // the previous split at q = 11 is 2 off and kept, at q = 12 it is 4 off and replaced.
  const std::vector<double> even(20, 1.0);
  CHECK(balancedSplit(even, 0, 11) == 11);
  CHECK(balancedSplit(even, 0, 9) == 9);
  CHECK(balancedSplit(even, 0, 12) == 10);
  CHECK(balancedSplit(even, 0, 8) == 10);
  // The slope phase's keep of kSampleSplitKeep (a twentieth: 1 of 20): q = 11 is 2 off and
  // replaced; with a keep of 0.1, q = 11 is kept.
  CHECK(balancedSplit(even, 0, 11, kSampleSplitKeep) == 10);
  CHECK(balancedSplit(even, 0, 11, 0.1) == 11);
  // A previous split outside index_min + 1 .. index_max (another frame) is not kept.
  CHECK(balancedSplit(even, 0, 0) == 10);
  CHECK(balancedSplit(even, 0, 20) == 10);
  CHECK(balancedSplit(even, 100, 121) == 110);
  CHECK(balancedSplit(even, 100, 111) == 111);
  // Ties go to the middle: costs 1, 0, 0, 1 balance at q = 1, 2 and 3; n / 2 = 2 wins.
  CHECK(balancedSplit({1.0, 0.0, 0.0, 1.0}, 0, std::numeric_limits<int>::min()) == 2);
  // One slice: the second half takes it; two: one each.
  CHECK(balancedSplit({3.0}, 7, 8) == 7);
  CHECK(balancedSplit({3.0, 1.0}, 7, std::numeric_limits<int>::min()) == 8);
}

TEST_CASE("the slope lanes' split balances the previous step's samples per slice (the dome on one side of the blade)") {
  // The experiment's 5 m blade and off-centre dome (centre (4, 1.5)): once the wedge climbs
  // the dome, the slices on its side (+y) sample several times the cells of those on flat
  // ground, and the split between the two half marches moves towards them
  // (CuttingModel::splitIndex). The split of a step is formed from the samples of the step
  // before: the halves' sums of those samples must differ by at most kSampleSplitKeep of the
  // total (the kept split) plus one slice (the best split's granularity). A split by slice
  // count alone, the middle, leaves the halves 3.6x apart in the last step.
  const Vec2 centre(4.0, 1.5);
  auto dome = makeDomeTerrain(0.0, centre, 2.0, 0.8);
  PlateCut cut(*dome, Vec3(-1.2, -2.8, -0.6), Vec3(5.6, 2.8, 1.2), kDx, 5.0, 2.5, 0.08);
  cut.place(platePose(deg(60), Vec3(0, 0, -0.25)));
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  CuttingResult previous;
  int checked = 0;
  double widest = 1.0;  // largest ratio of the two halves' sums seen
  for (int n = 0; n < 70; ++n) {  // the tip from x = 0 to 3.5 m (the dome's top at 4 m)
    cut.move(Vec3(0.05, 0, 0), 1);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    REQUIRE(finiteSlices(r));
    Vec3 point = Vec3::Zero(), normal = Vec3::Zero();
    REQUIRE(model.laneBoundary(point, normal));
    // Every slice had a line in the step before (no fallback cost by window): the split of
    // this step balanced those samples.
    bool all = !previous.slices.empty() && previous.slices.size() == r.slices.size();
    for (const SliceRecord& s : previous.slices) all = all && s.active && s.samples > 0;
    if (all) {
      double below = 0.0, above = 0.0, largest = 0.0;
      for (const SliceRecord& s : previous.slices) {
        (normal.dot(s.centre - point) < 0.0 ? below : above) += double(s.samples);
        largest = std::max(largest, double(s.samples));
      }
      CAPTURE(n);
      CAPTURE(below);
      CAPTURE(above);
      CHECK(std::abs(below - above) <= kSampleSplitKeep * (below + above) + largest);
      widest = std::max(widest, std::max(below, above) / std::min(below, above));
      ++checked;
    }
    previous = r;
  }
  // The samples per slice became uneven enough that a split by slice count would fail the
  // check above (the +y half holds the dome's slices).
  double even_split_ratio = 0.0;
  {
    double minus = 0.0, plus = 0.0;
    for (const SliceRecord& s : previous.slices) (s.centre.y() < 0.0 ? minus : plus) += double(s.samples);
    even_split_ratio = plus / minus;
  }
  MESSAGE("split: " << checked << " steps checked, largest half ratio " << widest
          << ", the middle split's ratio in the last step " << even_split_ratio);
  CHECK(checked > 60);
  CHECK(even_split_ratio > 2.0);
}
