// The discretised 3D model end to end: a plate carved through a grid for a few steps, then
// CuttingModel::evaluate, against the 2D FEE of the same inputs and the geometry's demands.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cutting/cutting_model.h"
#include "cutting/cutting_scenario.h"
#include "test_process.h"

using namespace terracut;
using namespace terracut::test;

namespace {
constexpr double kDx = 0.05;

bool finite(const Vec3& v) { return v.allFinite(); }

void checkFinite(const CuttingResult& r) {
  CHECK(finite(r.force));
  CHECK(finite(r.torque));
  CHECK(std::isfinite(r.normal));
  CHECK(std::isfinite(r.tangential));
  CHECK(std::isfinite(r.depth_mean));
  CHECK(std::isfinite(r.rho_mean));
  CHECK(std::isfinite(r.alpha_mean));
  for (const SliceRecord& s : r.slices) {
    CHECK(finite(s.force));
    CHECK(finite(s.line_a));
    CHECK(finite(s.line_b));
    CHECK(finite(s.application_point));
    CHECK(std::isfinite(s.depth));
    CHECK(s.depth >= 0.0);
    CHECK(std::isfinite(s.beta));
  }
}

struct FlatCut {
  PlateCut cut;
  double width;
  FlatCut(double rake, double depth, double width = 1.0, double march = 1.5, double height = 0.0,
          double thickness = 0.05)
      : cut(*makePlaneTerrain(height),
            Vec3(-0.3 - (depth + 0.4) / std::tan(std::max(rake, deg(30))), -0.5 * width - 0.2, -depth - 0.3),
            Vec3(0.3 + march, 0.5 * width + 0.2, 0.45), kDx, width, (depth + 0.4) / std::sin(rake), thickness),
        width(width) {
    cut.place(platePose(rake, Vec3(0, 0, height - depth)));
    cut.move(Vec3(0.08, 0, 0), 8);  // 0.01 m per step: a 1 m/s cut at dt = 0.01 s
  }
};

CuttingResult evaluateFlat(FlatCut& f, double march = 1.5, const Vec3& v = Vec3(1, 0, 0)) {
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slope_march = march;
  CuttingModel model(soil, cfg, *f.cut.tool);
  return model.evaluate(*f.cut.grid, f.cut.last, f.cut.input(v));
}
}  // namespace

TEST_CASE("flat ground, rake 45/60/90 deg, depth 0.25/0.5/1.0 m: geometry and force against the 2D FEE") {
  const SoilParams soil;
  for (double rake_deg : {45.0, 60.0, 90.0}) {
    for (double depth : {0.25, 0.5, 1.0}) {
      CAPTURE(rake_deg);
      CAPTURE(depth);
      FlatCut f(deg(rake_deg), depth);
      const CuttingResult r = evaluateFlat(f);
      checkFinite(r);
      REQUIRE(r.slices_active == 10);
      for (const SliceRecord& s : r.slices) {
        CAPTURE(s.index);
        CHECK(s.active);
        CHECK(std::abs(s.alpha) < deg(1.0));
        CHECK(std::abs(s.rho - deg(rake_deg)) < deg(1.0));
        CHECK(std::abs(s.depth - depth) < kDx / 4);
        CHECK(s.width == doctest::Approx(0.1).scale(0).epsilon(1e-9));
      }
      // The 2D reference with the exact inputs and the same slice velocity (1, 0) in (h, u).
      const WedgeInput in{0.0, deg(rake_deg), depth, 0.0};
      const FeeResult ref = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1.0);
      const Vec2 ref2 = f.width * toolForcePerWidth(ref, in);
      const Vec3 ref3(ref2.x(), 0.0, ref2.y());
      CHECK((r.force - ref3).norm() < 0.03 * ref3.norm());
      CHECK(r.normal == doctest::Approx(f.width * ref.normal_per_width).scale(0).epsilon(0.03));
      CHECK(std::abs(r.force.y()) < 1e-9 * ref3.norm());
      // Symmetric blade: no moment about the vertical axis or the cutting direction.
      CHECK(std::abs(r.torque.z()) < 1e-6 * ref3.norm());
      CHECK(std::abs(r.torque.x()) < 1e-6 * ref3.norm());
      // Flat ground, horizontal cut: the horizontal resistance is F sin(rho + delta') + adhesion (0).
      CHECK(-r.force.x() == doctest::Approx(f.width * ref.force_per_width * std::sin(deg(rake_deg) + ref.delta_eff)).scale(0).epsilon(0.03));
      CHECK(r.depth_mean == doctest::Approx(depth).scale(0).epsilon(0.025));
      // White line: along L (horizontal), length d (cot rho + cot beta).
      const SliceRecord& s = r.slices[5];
      CHECK(std::abs(s.line_a.z() - s.line_b.z()) < 1e-9);
      CHECK((s.line_b - s.line_a).norm() ==
            doctest::Approx(s.depth * (1.0 / std::tan(s.rho) + 1.0 / std::tan(s.beta))).scale(0).epsilon(1e-9));
    }
  }
}

TEST_CASE("flat cut: the pitch moment about the cutting edge is each FEE term's normal force times its lever") {
  // Soil with cohesion and adhesion, so that three terms of Eq. 1 act (weight, cohesion,
  // adhesion; Q = 0). Each term's force acts normal to the blade as F_t cos(delta') (plus
  // its tangential part along the blade, which has no moment about the edge) at its own
  // resultant, a fraction lambda_t of the submerged length l = d / sin(rho) up from the edge.
  // The model's choice (docs/wedge_physics.md): the weight term's pressure is triangular
  // (zero at the surface, largest at the tip), its resultant at lambda = 1/3 from the tip; the
  // cohesion and adhesion terms are uniform along the blade, lambda = 1/2. About the edge (the
  // pose origin, width axis +y) the soil pushes the blade back:
  // M_y = -w l cos(delta') sum_t lambda_t F_t.
  constexpr double kLeverWeight = 1.0 / 3.0, kLeverCohesion = 0.5, kLeverAdhesion = 0.5;
  SoilParams soil;
  soil.c = 4000.0;   // [Pa]
  soil.ca = 1500.0;  // [Pa]
  for (double rake_deg : {45.0, 60.0, 90.0}) {
    CAPTURE(rake_deg);
    const double d = 1.0, rho = deg(rake_deg);
    FlatCut f(rho, d);
    CuttingConfig cfg;
    cfg.slope_march = 1.5;
    CuttingModel model(soil, cfg, *f.cut.tool);
    const CuttingResult r = model.evaluate(*f.cut.grid, f.cut.last, f.cut.input(Vec3(1, 0, 0)));
    REQUIRE(r.slices_active == 10);
    const WedgeInput in{0.0, rho, d, 0.0};
    const FeeResult ref = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1.0);
    REQUIRE_FALSE(ref.singular);
    const double Fg = soil.gamma * d * d * ref.N_gamma, Fc = soil.c * d * ref.N_c, Fa = ref.ca_eff * d * ref.N_a;
    REQUIRE(std::abs(Fg + Fc + Fa - ref.force_per_width) <= 1e-12 * ref.force_per_width);
    const double l = d / std::sin(rho);
    const double expected = -f.width * l * std::cos(ref.delta_eff) *
                            (kLeverWeight * Fg + kLeverCohesion * Fc + kLeverAdhesion * Fa);
    INFO("M_y " << r.torque.y() << " N m, hand-computed " << expected << " N m (terms " << Fg << ", " << Fc << ", "
                << Fa << " N/m, l = " << l << " m)");
    // 3% for the force (the flat tests) and dx / (4 d) for the lever (edge and surface
    // each resolved to dx/4 in depth): 4.25% at d = 1 m.
    CHECK(std::abs(r.torque.y() - expected) <= (0.03 + kDx / (4 * d)) * std::abs(expected));
    // The lever alone, against the model's own normal force and the 2D lever of the same
    // terms: M_y = -N l lambda, lambda = (lambda_g F_g + lambda_c F_c + lambda_a F_a) / F, to
    // dx / (4 d).
    const double lambda = (kLeverWeight * Fg + kLeverCohesion * Fc + kLeverAdhesion * Fa) / ref.force_per_width;
    CHECK(std::abs(r.torque.y() + r.normal * l * lambda) <= kDx / (4 * d) * std::abs(r.normal * l * lambda));
  }
}

TEST_CASE("an edge slice clipped to the tool: its force acts, and its velocity is taken, in its clipped strip") {
  // A 1 m plate (y in [-0.5, 0.5]) at 60 deg, 0.5 m deep, with slices of 0.3 and 0.7 m: the
  // edge slices [-0.6, -0.3) and [0.3, 0.6), or [-0.7, 0) and [0, 0.7), are clipped to the
  // plate. Hand values: each slice's application point and centre lie on the middle of its
  // clipped strip, y = -0.4, -0.15, 0.15, 0.4 and y = -0.25, 0.25 (the unclipped mid-planes,
  // where they were before, are -0.45 and 0.45, and -0.35 and 0.35: for 0.7 m slices outside
  // the plate's half-widths' middles). With omega = 0.4 rad/s about the vertical the slice
  // velocity at the centre is 1 - 0.4 y along x.
  for (double ws : {0.3, 0.7}) {
    CAPTURE(ws);
    FlatCut f(deg(60), 0.5);
    SoilParams soil;
    CuttingConfig cfg;
    cfg.slope_march = 1.5;
    cfg.slice_width = ws;
    CuttingModel model(soil, cfg, *f.cut.tool);
    const CuttingResult r = model.evaluate(*f.cut.grid, f.cut.last, f.cut.input(Vec3(1, 0, 0), Vec3(0, 0, 0.4)));
    const std::vector<double> expected = ws < 0.5 ? std::vector<double>{-0.4, -0.15, 0.15, 0.4} : std::vector<double>{-0.25, 0.25};
    REQUIRE(r.slices.size() == expected.size());
    for (size_t q = 0; q < expected.size(); ++q) {
      const SliceRecord& s = r.slices[q];
      CAPTURE(s.index);
      REQUIRE(s.active);
      const double y = expected[q];
      CHECK(std::abs(s.application_point.y() - y) < 1e-9);
      CHECK(std::abs(s.centre.y() - y) < 1e-9);
      CHECK(std::abs(s.velocity.x() - (1.0 - 0.4 * y)) < 1e-9);
    }
  }
}

TEST_CASE("a vertical tine whose sides lie a quarter cell past a vertex column: its edge slices cut in every step") {
  // A 0.25 m plate at rake 90 deg, 0.4 m deep, its sides at y = -0.075 and 0.175 m on a grid
  // of dx = w_s = 0.1 m (columns at y = -0.1, 0, 0.1, 0.2): the edge slices [-0.075, -0.05)
  // and [0.15, 0.175) hold no vertex column. Pushed 0.02 m per step (a fifth of a cell), the
  // columns just beyond the sides lose volume only in some steps; in the others an edge slice
  // has no P_t of its own and must take those of the column within dx / 2 of its overlap.
  // Before, its fallback window was centred on the unclipped mid-plane (y = -0.1 or 0.2),
  // reached no column, and the slice had no seed, no line and no force in 2 steps of 5: the
  // step's normal force was 0.9 of the others'. Hand values: the force of every step is the
  // width times the 2D FEE's for rho 90 deg, alpha 0, d 0.4 m.
  // Other sideways placements as well: 1e-6 m off moved the loss to the other side, and at
  // 0, 0.03 and 0.075 m the sides lie elsewhere between the columns.
  const SoilParams soil;
  const double dx = 0.1, width = 0.25, ground = 0.037, depth = 0.4;
  const WedgeInput in{0.0, deg(90), depth, 0.0};
  const FeeResult ref = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1.0);
  for (const double y : {0.05, 0.05 + 1e-6, 0.0, 0.03, 0.075}) {
    CAPTURE(y);
    PlateCut cut(*makePlaneTerrain(ground), Vec3(-1, -1, -1), Vec3(3, 1, 0.6), dx, width, 0.8, 0.05);
    cut.place(platePose(deg(90), Vec3(0.013, y, ground - depth)));
    CuttingConfig cfg;
    cfg.slice_width = 0.1;
    CuttingModel model(soil, cfg, *cut.tool);
    for (int step = 1; step <= 10; ++step) {
      CAPTURE(step);
      cut.move(Vec3(0.02, 0, 0), 1);
      const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
      checkFinite(r);
      for (const SliceRecord& sl : r.slices) {
        CAPTURE(sl.index);
        CHECK(sl.active);
        CHECK(std::abs(sl.depth - depth) < dx / 4);
      }
      CHECK(r.normal == doctest::Approx(width * ref.normal_per_width).scale(0).epsilon(0.03));
    }
  }
}

TEST_CASE("a plate turned within its own plane (rolled, or yawed across the cut): the force is the integral of the 2D FEE over the wetted width") {
  // A plate at rake `rake`, its edge centre `depth` below flat ground at y = `y`, its width
  // axis turned within the plate's plane (the scene's width_axis made orthogonal to the normal,
  // as toolFrame does): 1 m plates at rake 60 deg, 0.3 m deep, rolled 10 and 20 deg about the
  // direction of travel and turned as the hard case "yawed" (width_axis (0.5, 0.866, 0)); a
  // 0.25 m plate rolled -12 deg, 0.2 m deep, a quarter cell off the columns. The slicing planes
  // are y = const (w = n_t x g), each cuts the plate in a line at rho = rake, and the velocity
  // (1, 0, 0) lies in them, so each plane's wedge is the 2D one at the depth d(y) of the
  // plate's lowest point in it, and the force is the integral of the 2D FEE's normal force over
  // y. Hand computation here: d(y) from the front face sampled on a grid (0.4 mm across, 601
  // points along), N(d) from solveFeeWithVelocity, the integral by the midpoint rule over 1 mm
  // bins; each slice's depth is d at its centre (the mid-plane of its clipped strip). Before,
  // the tool's sides were
  // taken from the corners of its box, whose top corners (out of the soil) lie up to 0.15 m
  // beyond the side at the ground: air slices beside the blade with forces, the step's force
  // 7-9 % high (10 deg) and varying by 2-4 % from step to step; an edge slice's tip was its
  // deepest P_t, not the plate's lowest point in its mid-plane; and the 0.25 m plate's edge
  // slice, whose tip walk started beside the plate's side, was 0.102 m deep for 0.182 m in one
  // step of five (the force 6 % low).
  // Three plates of bench_rolled_plates' sweep (2026-12-25), in its grid box, with its 1.2 m
  // plate length and its parameters to the last digit (the faults below depend on where the
  // vertices fall): a 1.422 m plate at rake 40.6
  // deg rolled 20.5 deg, whose shallow end's lower corner lies 0.13 m deep, had its side clipped
  // 0.2 m below the ground (the ground searched two cells in front of the plane, its t taken for
  // the plane's), so the side was taken 0.16 m inside the wetted width and the width was its
  // P_t's alone: 2.9 % below the integral in one step of five, 0.7-0.8 % below in the others. A
  // 0.422 m plate at rake 43.8 deg rolled 16 deg had an edge slice 7 mm wide beside its deep
  // corner whose tip walk found no tool within two cells below or the P_t's extent above: 0.046
  // m deep for 0.192 m. A 0.45 m plate at rake 43.8 deg rolled -14.6 deg, 0.353 m deep, had its
  // deep-corner edge slice (0.021 m) without P_t in one step of five (the one vertex column
  // within a cell of it lost no volume in that step): inactive, the step's force 4.8 % below
  // the integral against 1.1 % in the others (sliceToolPoints' window of two cells).
  // The integral is checked for the 1 m plates; the 0.25 m plate's four slices of 0.1 m are too
  // coarse for it (the edge slices' mid-plane depths stand for strips over which the depth falls
  // to 0: 3.2 % above the integral, a discretisation error of O(w_s), not of the depths). For
  // every plate the force is also checked against the same midpoint rule on the model's own
  // slices: the sum of each slice's width times N at the hand depth at its centre.
  struct Case {
    double rake_deg, width, y, depth;
    Vec3 w_in;
    bool integral;
    bool sweep = false;  // bench_rolled_plates' grid box and 1.2 m plate length (its cases at full precision)
  };
  const SoilParams soil;
  const double dx = 0.1;
  for (const Case& c : {Case{60, 1.0, 0.0, 0.3, Vec3(0, std::cos(deg(10)), std::sin(deg(10))), true},
                        Case{60, 1.0, 0.0, 0.3, Vec3(0, std::cos(deg(20)), std::sin(deg(20))), true},
                        Case{60, 1.0, 0.0, 0.3, Vec3(0.5, 0.866, 0.0), true},
                        Case{60, 0.25, 0.05, 0.2, Vec3(0, std::cos(deg(-12)), std::sin(deg(-12))), false},
                        // bench_rolled_plates 2 25 0.1, case 24
                        Case{40.644410607289174, 1.4220428735103243, -0.081925924398672606, 0.23670498803839954,
                             Vec3(0, std::cos(deg(20.532775851778936)), std::sin(deg(20.532775851778936))), true, true},
                        // bench_rolled_plates 5 23 0.1, case 22
                        Case{43.840994072007675, 0.42238619154536466, 0.051630454594748354, 0.22039003949835606,
                             Vec3(0, std::cos(deg(16.000062893090586)), std::sin(deg(16.000062893090586))), false, true},
                        // bench_rolled_plates 5 27 0.1, case 26
                        Case{43.812557751865548, 0.44980484426542766, 0.088951752790669442, 0.3532512283584841,
                             Vec3(0, std::cos(deg(-14.611043611923478)), std::sin(deg(-14.611043611923478))), true, true}}) {
    CAPTURE(c.w_in.transpose());
    CAPTURE(c.width);
    const Vec3 n(std::sin(deg(c.rake_deg)), 0.0, std::cos(deg(c.rake_deg)));
    auto normalPerWidth = [&](double d) {
      if (d <= 1e-9) return 0.0;
      return solveFeeWithVelocity(soil, WedgeInput{0.0, deg(c.rake_deg), d, 0.0}, Vec2(1, 0), -1.0).normal_per_width;
    };
    const Vec3 x = (c.w_in - c.w_in.dot(n) * n).normalized(), y = n.cross(x);
    const Vec3 tip(0, c.y, -c.depth);
    const double length = c.sweep ? 1.2 : 1.0;
    // lowest z of the front face per 1 mm bin of world y over [-1, 1]
    std::vector<double> zmin(2000, 1e9);
    // 0.4 mm apart across the width, under the bins' 1 mm, so that every bin the lower edge
    // crosses holds a point of it (at 600 points a 1.4 m plate left bins with only points above)
    const int across = int(std::ceil(c.width / 4e-4));
    for (int i = 0; i <= across; ++i) {
      for (int j = 0; j <= 600; ++j) {
        const Vec3 p = tip + c.width * (-0.5 + double(i) / across) * x + length * (j / 600.0) * y;
        const int bin = int(std::floor((p.y() + 1.0) * 1000.0));
        if (bin >= 0 && bin < 2000) zmin[size_t(bin)] = std::min(zmin[size_t(bin)], p.z());
      }
    }
    double expected = 0.0, y_lo = 1e9, y_hi = -1e9;
    for (size_t b = 0; b < zmin.size(); ++b) {
      if (!(zmin[b] < 0.0)) continue;
      expected += 1e-3 * normalPerWidth(-zmin[b]);
      y_lo = std::min(y_lo, -1.0 + 1e-3 * double(b));
      y_hi = std::max(y_hi, -1.0 + 1e-3 * double(b + 1));
    }
    auto depthAt = [&](double yq) { return -zmin[size_t(std::clamp(int(std::floor((yq + 1.0) * 1000.0)), 0, 1999))]; };
    Pose pose;
    pose.position = tip;
    pose.rotation = toolFrame(n, c.w_in);
    PlateCut cut(*makePlaneTerrain(0.0), c.sweep ? Vec3(-1.5, -1.5, -1.2) : Vec3(-1, -1, -1),
                 c.sweep ? Vec3(4.0, 1.5, 0.8) : Vec3(3.5, 1, 0.6), dx, c.width, length, 0.05);
    cut.place(pose);
    CuttingModel model(soil, CuttingConfig{}, *cut.tool);
    for (int step = 1; step <= 10; ++step) {
      CAPTURE(step);
      cut.move(Vec3(0.02, 0, 0), 1);
      const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
      checkFinite(r);
      if (c.integral) CHECK(r.normal == doctest::Approx(expected).scale(0).epsilon(0.02));
      double midpoint = 0.0;
      for (const SliceRecord& sl : r.slices) midpoint += sl.width * normalPerWidth(depthAt(sl.centre.y()));
      CHECK(r.normal == doctest::Approx(midpoint).scale(0).epsilon(0.02));
      for (const SliceRecord& sl : r.slices) {
        CAPTURE(sl.index);
        // no slice beyond the wetted width (to the bins' millimetre)
        CHECK(sl.centre.y() > y_lo - 1e-3);
        CHECK(sl.centre.y() < y_hi + 1e-3);
        CHECK(std::abs(sl.depth - depthAt(sl.centre.y())) < dx / 4);
      }
    }
  }
}

TEST_CASE("against `terracut fee` (the command's force_per_width for the same wedge)") {
  FlatCut f(deg(60), 0.5);
  const CuttingResult r = evaluateFlat(f);
  REQUIRE(r.slices_active == 10);
  const SliceRecord& s = r.slices[5];
  char cmd[512];
  std::snprintf(cmd, sizeof cmd,
                "%s fee --rho_deg 60 --alpha_deg 0 --phi_deg 35 --delta_deg 20 --depth 0.5 --gamma 17658 "
                "--c 0 --ca 0 --Q 0 --v_bw %.17g --c1 100",
                TERRACUT_BINARY, s.v_bw);
  const test::CapturedCommand fee = test::captureCommand(cmd);
  const std::string& out = fee.out;
  INFO("terracut fee said: " << out);
  REQUIRE(fee.code == 0);
  const auto at = out.find("\"force_per_width\"");
  REQUIRE(at != std::string::npos);
  const double fpw = std::stod(out.substr(out.find(':', at) + 1));
  CHECK(r.normal / std::cos(s.delta_eff) == doctest::Approx(f.width * fpw).scale(0).epsilon(0.03));
}

TEST_CASE("a plate thicker than two cells just touching the surface: the depth is the edge's, the force rises") {
  // 0.3 m thick (6 dx) at 60 deg, the ground lifted off the vertex lattice: at these depths
  // no P_t lies on the front face, and their centroid lies inside the plate (the tip on its
  // tip face, below the edge by the offset times the normal's vertical part, 0.5). The plane
  // goes through the front face found from the front-most P_t (a tip-face point next to the
  // edge) by walking along the normal with the tool's SDF.
  double previous = -1.0;
  for (double depth : {0.01, 0.02, 0.03, 0.04, 0.06}) {
    CAPTURE(depth);
    FlatCut f(deg(60), depth, 0.6, 0.8, 0.013, 0.3);
    const CuttingResult r = evaluateFlat(f, 0.8);
    checkFinite(r);
    REQUIRE(r.slices_active > 0);
    CHECK(std::abs(r.depth_mean - depth) < kDx / 4);
    const double F = r.force.norm();
    CHECK(F >= previous);
    previous = F;
  }
}

TEST_CASE("plates a tenth of dx thick and thinner find their edge in every step: every slice's depth is the cut's") {
  // 0.3 m deep at 60 deg, dx 0.1, 2 cm per step (the hard case thin_tool). The lowest P_t lags
  // the edge by up to a cell, and the tip walk runs a tenth of a cell behind the fitted plane:
  // on the back face of a 1 cm plate, or along its front face when the plane lies in front of
  // it. The walk then missed the edge in one step of five, and some slices were a cell or two
  // short (depth 0.11-0.24 m, the force half); now it runs through the deepest point of the plate.
  // The last run has the 1 cm plate as the lip of a mesh tool whose box is 0.6 m thick (a top
  // plate reaching back, experiments/hard/assets/thin_walled_tool.obj): the walk is sized by
  // the tool's thinnest wall, not its box (ToolShape::thinnest).
  const double dx = 0.1, depth = 0.3;
  struct Plate {
    double thickness;  ///< [m]
    bool mesh;         ///< the lip of the thin-walled mesh tool instead of a plate
  };
  for (const Plate plate : {Plate{0.002, false}, Plate{0.005, false}, Plate{0.01, false}, Plate{0.01, true}}) {
    CAPTURE(plate.thickness);
    CAPTURE(plate.mesh);
    PlateCut cut(*makePlaneTerrain(0.0), Vec3(-1.0, -1.0, -1.0), Vec3(3.5, 1.0, 0.6), dx, 1.0, 1.0, plate.thickness);
    if (plate.mesh) {
      cut.tool = makeMeshTool(std::string(TERRACUT_SOURCE_DIR) + "/experiments/hard/assets/thin_walled_tool.obj");
    }
    cut.place(platePose(deg(60), Vec3(0, 0, -depth)));
    SoilParams soil;
    CuttingConfig cfg;
    CuttingModel model(soil, cfg, *cut.tool);
    for (int n = 0; n < 20; ++n) {
      CAPTURE(n);
      cut.move(Vec3(0.02, 0, 0), 1);
      const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
      checkFinite(r);
      CHECK(r.slices_active == 10);
      for (const SliceRecord& sl : r.slices) {
        if (!sl.active) continue;
        CAPTURE(sl.index);
        CHECK(std::abs(sl.depth - depth) < dx / 4);
      }
    }
  }
}

TEST_CASE("a thin plate whose lower part hangs in a slot under the soil: the walk stops where the soil in front ends") {
  // Soil 0.2 m thick (z in [-0.2, 0]) over a slot of air down to z = -0.8; a 1 cm plate at
  // 60 deg (thin at dx 0.05) with its edge at z = -0.6 cuts the soil layer only. The slope
  // line is the layer's top (its underside faces down: facingWeight), and the tip walk from
  // the lowest P_t ends where the soil in front of the face ends: the depth is the layer's,
  // to a cell (without that check the walk's first two cells went into the void: 0.23-0.29
  // m; the far walk of thin tools would reach the edge, 0.6 m).
  const double dx = 0.05;
  PlateCut cut(*makePlaneTerrain(0.0), Vec3(-1.0, -1.0, -1.0), Vec3(2.5, 1.0, 0.6), dx, 1.0, 1.2, 0.01);
  auto slot = makeBoxTool(Vec3(-0.9, -0.9, -0.8), Vec3(2.4, 0.9, -0.2));
  carve(*cut.grid, *slot, Pose{}, Pose{}, cut.options);
  cut.place(platePose(deg(60), Vec3(0, 0, -0.6)));
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  int active = 0;
  for (int n = 0; n < 20; ++n) {
    CAPTURE(n);
    cut.move(Vec3(0.02, 0, 0), 1);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    checkFinite(r);
    for (const SliceRecord& sl : r.slices) {
      if (!sl.active) continue;
      CAPTURE(sl.index);
      ++active;
      CHECK(std::abs(sl.depth - 0.2) < dx);
    }
  }
  CHECK(active >= 100);
}

TEST_CASE("a plate cutting a shelf over air: the line is the shelf's top, the depth the shelf's") {
  // The hard case overhang (experiments/hard/assets/overhang.obj): soil is a block x in [1, 4],
  // z in [-1, 0] with a 0.3 m shelf over air at x in [0.5, 1]. A 5 cm plate at 60 deg, its
  // edge at z = -0.5, cuts the shelf; its lower part hangs in the air below it. The march
  // reaches the shelf's underside and, through it, the block's face below the shelf: with
  // them in the line (no facing weight, no dead end) the slices were singular or clamped at
  // 80 deg (peaks of 2.35 MN) or had no line at all; the tip walk's two cells into the air
  // gave depths of 0.28-0.46 m. Now: the shelf's top (alpha 0) and its thickness, to a cell.
  const double dx = 0.1;
  const auto terrain = makeMeshTerrain(std::string(TERRACUT_SOURCE_DIR) + "/experiments/hard/assets/overhang.obj");
  PlateCut cut(*terrain, Vec3(-1.0, -1.0, -1.0), Vec3(3.5, 1.0, 0.6), dx, 1.0, 1.0, 0.05);
  cut.place(platePose(deg(60), Vec3(0, 0, -0.5)));
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  int active_steps = 0;
  for (int n = 0; n < 40; ++n) {
    CAPTURE(n);
    cut.move(Vec3(0.02, 0, 0), 1);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    checkFinite(r);
    active_steps += r.slices_active > 0;
    for (const SliceRecord& sl : r.slices) {
      if (!sl.active) continue;
      CAPTURE(sl.index);
      CHECK(std::abs(sl.alpha) < 1e-6);
      CHECK(std::abs(sl.depth - 0.3) < dx);
    }
  }
  CHECK(active_steps >= 5);  // the plate meets the shelf at about x = 0.62 m (step 31)
}

TEST_CASE("tool just touching the surface: the force falls continuously to 0") {
  const SoilParams soil;
  double previous = -1.0, first = 0.0, last = 0.0;
  for (double depth : {0.0, 0.01, 0.02, 0.03, 0.04, 0.06, 0.1, 0.2}) {
    CAPTURE(depth);
    FlatCut f(deg(60), depth, 0.6, 0.8, 0.013);
    const CuttingResult r = evaluateFlat(f, 0.8);
    checkFinite(r);
    const double F = r.force.norm();
    const WedgeInput in{0.0, deg(60), depth, 0.0};
    const FeeResult ref = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1.0);
    const double F2d = f.width * toolForcePerWidth(ref, in).norm();
    // Either the model sees the cut (and then matches the 2D force within the 3% of the
    // flat tests plus the depth resolution dx/4) or it sees none yet.
    if (r.slices_active > 0) {
      CHECK(std::abs(r.depth_mean - depth) < kDx / 4);
    }
    CHECK(F <= 1.03 * f.width * toolForcePerWidth(solveFeeWithVelocity(soil, WedgeInput{0.0, deg(60), depth + kDx / 4, 0.0}, Vec2(1, 0), -1.0), in).norm() + 1e-9);
    CHECK(F >= previous);  // non-decreasing with depth
    // From two cells deep the model must see the whole cut: at least 97% of the 2D force
    // one depth resolution (dx/4) shallower, i.e. the 3% of the flat tests below F2d(d - dx/4).
    if (depth >= 2 * kDx) {
      const WedgeInput shallower{0.0, deg(60), depth - kDx / 4, 0.0};
      const double F2d_lo = f.width * toolForcePerWidth(solveFeeWithVelocity(soil, shallower, Vec2(1, 0), -1.0), shallower).norm();
      INFO("F " << F << " N, 2D at d: " << F2d << " N, at d - dx/4: " << F2d_lo << " N");
      CHECK(F >= 0.97 * F2d_lo);
    }
    if (depth == 0.0) first = F;
    last = F;
    previous = F;
  }
  CHECK(first < 0.01 * last);  // touching (d = 0) against d = 0.2 m
}

TEST_CASE("fully buried tool: the wedge runs to the surface, the contact covers the blade only") {
  // A vertical plate 0.4 m long, top 0.3 m below the ground.
  PlateCut cut(*makePlaneTerrain(0.0), Vec3(-0.5, -0.5, -1.0), Vec3(1.6, 0.5, 0.3), kDx, 0.6, 0.4, 0.05);
  cut.place(platePose(deg(90), Vec3(0, 0, -0.7)));
  cut.move(Vec3(0.08, 0, 0), 8);
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slope_march = 1.2;
  CuttingModel model(soil, cfg, *cut.tool);
  const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
  checkFinite(r);
  REQUIRE(r.slices_active > 0);
  for (const SliceRecord& s : r.slices) {
    if (!s.active) continue;
    CAPTURE(s.index);
    CHECK(s.probed);
    CHECK(s.depth == doctest::Approx(0.7).scale(0).epsilon(0.02));
    CHECK(s.rho == doctest::Approx(deg(90)).scale(0).epsilon(0.01));
    // Both ends of the contact (the tip, the top of P_t) resolved to dx/4: the length to dx/2,
    // the application point (the moment arm) to dx/4. Cohesionless soil without adhesion:
    // only the weight term acts, its pressure grows linearly with depth below the surface
    // (docs/wedge_physics.md), so on the contact from 0.3 m to 0.7 m deep its resultant lies
    // at the trapezoid's centroid depth (2/3) (0.7^3 - 0.3^3) / (0.7^2 - 0.3^2) = 0.5267 m.
    CHECK(std::abs(s.submerged_length - 0.4) <= kDx / 2);
    const double z_resultant = -(2.0 / 3.0) * (0.343 - 0.027) / (0.49 - 0.09);
    CHECK(std::abs(s.application_point.z() - z_resultant) <= kDx / 4);
  }
  CHECK(r.force.x() < 0.0);
}

TEST_CASE("vertical soil face in front of the tool: alpha clamped to 80 deg, singular cap, finite") {
  Cliff cliff(0.3, 1.0);
  PlateCut cut(cliff, Vec3(-1.8, -0.5, -1.0), Vec3(1.2, 0.5, 1.2), kDx, 0.6, 2.5, 0.05);
  cut.place(platePose(deg(60), Vec3(0.38, 0, -0.5)));
  cut.move(Vec3(0.04, 0, 0), 4);
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slope_march = 0.5;  // the march stays on the face: the cliff top is 0.7 m from the tool
  CuttingModel model(soil, cfg, *cut.tool);
  const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
  checkFinite(r);
  REQUIRE(r.slices_active > 0);
  for (const SliceRecord& s : r.slices) {
    if (!s.active) continue;
    CAPTURE(s.index);
    CHECK(std::abs(s.alpha_raw - deg(90)) < deg(1.0));
    CHECK(s.alpha == doctest::Approx(deg(80)).scale(0));
    CHECK(s.rho == doctest::Approx(deg(140)).scale(0).epsilon(0.01));
    // The tool line crosses the face x = 0.3 at 0.12 / cos 60 = 0.24 m above the tip.
    CHECK(std::abs(s.submerged_length - 0.24) <= kDx / 2);  // both ends to dx/4
    CHECK(s.singular);  // delta + rho + phi = 195 deg >= 180 deg
  }
  CHECK(r.slices_singular == r.slices_active);
}

TEST_CASE("tool leaving the soil: depth follows the tip up, then no force") {
  FlatCut f(deg(60), 0.3, 0.6, 1.0, 0.013);
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slope_march = 1.0;
  CuttingModel model(soil, cfg, *f.cut.tool);
  double tip_depth = 0.3;
  for (int step = 0; step < 40; ++step) {
    f.cut.move(Vec3(0.01, 0, 0.01), 1);
    tip_depth -= 0.01;
    const CuttingResult r = model.evaluate(*f.cut.grid, f.cut.last, f.cut.input(Vec3(1, 0, 1)));
    CAPTURE(step);
    checkFinite(r);
    if (tip_depth > 0.05) {
      REQUIRE(r.slices_active > 0);
      CHECK(std::abs(r.depth_mean - tip_depth) < kDx / 4);
    }
    if (tip_depth < -0.05) {
      CHECK(r.slices_active == 0);
      CHECK(r.force.norm() == 0.0);
    }
  }
}

TEST_CASE("blade reaching a dome's side: only the slices on that side cut, moment about z > 0") {
  // Blade 3 m wide (y in [-1.5, 1.5]) with its edge 0.05 m above the plane, dome centred at y = 1.2.
  auto dome = makeDomeTerrain(0.0, Vec2(1.4, 1.2), 1.0, 0.8);
  PlateCut cut(*dome, Vec3(-1.8, -1.7, -0.3), Vec3(2.6, 1.7, 1.3), kDx, 3.0, 2.0, 0.05);
  cut.place(platePose(deg(60), Vec3(0.55, 0, 0.05)));
  cut.move(Vec3(0.1, 0, 0), 10);
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
  checkFinite(r);
  REQUIRE(r.slices_active > 0);
  int active = 0;
  for (const SliceRecord& s : r.slices) {
    if (!s.active) continue;
    ++active;
    CHECK(s.centre.y() > 0.0);
  }
  CHECK(r.alpha_mean > 0.0);  // on the whole the dome rises in front of the blade
  CHECK(active < 30);       // the blade has 30 slices; only part of it touches the dome
  CHECK(r.force.x() < 0.0);
  // Resistance (-x) acting at y > 0: tau_z = -y F_x > 0.
  CHECK(r.torque.z() > 0.0);
  // The moment is that of the slice forces at their application points.
  Vec3 tau = Vec3::Zero();
  for (const SliceRecord& s : r.slices) tau += (s.application_point - cut.pose.position).cross(s.force);
  CHECK((tau - r.torque).norm() < 1e-9 * r.torque.norm());
  MESSAGE("dome: active " << active << " of " << r.slices.size() << " slices, force " << r.force.transpose()
          << " N, torque " << r.torque.transpose() << " N m");
}

TEST_CASE("rotating tool: v + omega x r per slice, v_bw and delta' change sign") {
  FlatCut f(deg(60), 0.5);
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slope_march = 1.5;
  CuttingModel model(soil, cfg, *f.cut.tool);
  // Rotation about a boom pivot behind the tool at ground level, plus a forward drive.
  const Vec3 pivot(-3.0, 0.0, 0.0);
  int up = 0, down = 0;
  for (double wy : {0.4, 0.2, 0.0, -0.4, -0.8}) {
    CAPTURE(wy);
    const Vec3 omega(0, wy, 0);
    const Vec3 v = Vec3(1, 0, 0) + omega.cross(f.cut.pose.position - pivot);
    const CuttingResult r = model.evaluate(*f.cut.grid, f.cut.last, f.cut.input(v, omega));
    checkFinite(r);
    REQUIRE(r.slices_active == 10);
    const SliceRecord& s = r.slices[3];
    const Vec3 expect = v + omega.cross(s.centre - f.cut.pose.position);
    CHECK((s.velocity - expect).norm() < 1e-12);
    CHECK(std::abs(s.v_bw) > 0.0);
    CHECK(s.delta_eff * s.v_bw <= 0.0);        // Eq. 3: delta' = tanh(-c1 v_bw) delta
    CHECK(s.tangential * s.v_bw <= 1e-9);      // friction opposes the slip along the blade
    (s.v_bw > 0.0 ? up : down)++;
  }
  CHECK(up > 0);
  CHECK(down > 0);
}

TEST_CASE("SliceTable: per slice index a value or none, over indices below, inside and above those set") {
  SliceTable<double> t;
  CHECK(t.find(0) == nullptr);
  t.set(3, 1.5);
  REQUIRE(t.find(3) != nullptr);
  CHECK(*t.find(3) == 1.5);
  CHECK(t.find(2) == nullptr);
  CHECK(t.find(4) == nullptr);
  t.set(-2, -7.0);  // below the first index: the table grows at its front, the values stay
  t.set(6, 2.5);    // beyond the last
  CHECK(*t.find(-2) == -7.0);
  CHECK(*t.find(3) == 1.5);
  CHECK(*t.find(6) == 2.5);
  for (int k : {-3, -1, 0, 1, 2, 4, 5, 7}) CHECK(t.find(k) == nullptr);
  t.set(3, 4.0);  // a new value replaces the old one
  CHECK(*t.find(3) == 4.0);
  t.clear();
  for (int k = -3; k <= 7; ++k) CHECK(t.find(k) == nullptr);
  t.set(0, 9.0);  // after clear(): set again
  CHECK(*t.find(0) == 9.0);
  CHECK(t.find(3) == nullptr);
}
