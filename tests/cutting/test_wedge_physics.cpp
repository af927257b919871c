// Issue 12, wedge physics (docs/wedge_physics.md): surcharge as a load on the trial wedge
// (Q(beta) inside the minimisation), the application point of each FEE term, and the modes
// of the velocity decomposition of Eq. 3. Closed forms: Rankine's passive pressure with a
// surcharge (F = (gamma d^2 / 2 + P d) Kp, its resultant's height), the reciprocal basis.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "cutting/cutting_model.h"
#include "cutting/cutting_scenario.h"
#include "cutting/fee.h"
#include "cutting/fee_test_helpers.h"
#include "test_process.h"

using namespace terracut;
using terracut::test::kDeg;
using terracut::test::wedgeDeg;

namespace {

double relErr(double a, double b) { return std::abs(a - b) / std::abs(b); }

/// Rankine's passive coefficient tan^2(45 deg + phi / 2).
double kp(double phi) { return std::pow(std::tan(0.25 * terracut::test::kPi + 0.5 * phi), 2); }

/// The static wedge (Eq. 3 saturated to delta' = delta): v_bw . i_b -> -infinity.
FeeResult staticWedge(const SoilParams& soil, const WedgeInput& in) { return solveFee(soil, in, -1e9); }

std::string runFee(const std::string& args, int* code) {
  const test::CapturedCommand c = test::captureCommand(std::string("\"") + TERRACUT_BINARY + "\" fee " + args + " 2>&1");
  *code = c.code;
  return c.out;
}

}  // namespace

// ---- item 1: surcharge as a load on the wedge -------------------------------------------

TEST_CASE("uniform surcharge pressure: Rankine F = (gamma d^2 / 2 + P d) Kp, beta unmoved") {
  SoilParams soil;
  soil.delta = 0.0;  // smooth vertical wall on flat ground: Rankine
  const double d = 0.6, K = kp(soil.phi);
  const double beta_rankine = 0.25 * terracut::test::kPi - 0.5 * soil.phi;
  for (double P : {0.0, 2000.0, 20000.0, 200000.0}) {
    CAPTURE(P);
    WedgeInput in = wedgeDeg(0, 90, d, 0.0);
    in.q_pressure = P;
    const FeeResult r = staticWedge(soil, in);
    REQUIRE(r.active);
    REQUIRE_FALSE(r.singular);
    const double F = (0.5 * soil.gamma * d * d + P * d) * K;
    CHECK(relErr(r.force_per_width, F) < 1e-9);
    // N_q = 2 N_gamma on flat ground: the optimum beta does not move with P.
    CHECK(std::abs(r.beta - beta_rankine) < 1e-7);
    // The optimum carries the load on its own surface, P d (cot rho + cot beta).
    CHECK(relErr(r.Q + 1e-300, P * d / std::tan(beta_rankine) + 1e-300) < 1e-7);
    CHECK(relErr(r.wedge_length, d / std::tan(beta_rankine)) < 1e-7);
  }
}

TEST_CASE("a beta-independent Q flattens the wedge, a load lying on L does not") {
  // The defect of issue 12: with Q given per width, dN_Q/dbeta > 0 pulls beta down as Q
  // grows. With the same load spread uniformly on L, beta stays at the weight-only optimum.
  SoilParams soil;
  const WedgeInput base = wedgeDeg(0, 60, 0.25, 0.0);
  const double beta0 = staticWedge(soil, base).beta;
  WedgeInput q_fixed = base;
  q_fixed.Q = 18000.0;
  CHECK(staticWedge(soil, q_fixed).beta < beta0 - 10 * kDeg);
  WedgeInput q_on_l = base;
  q_on_l.q_pressure = 18000.0 / 2.3;  // ~18 kN/m over a 2.3 m strip
  CHECK(std::abs(staticWedge(soil, q_on_l).beta - beta0) < 1e-7);
}

TEST_CASE("a load profile along L: a uniform profile equals the pressure, a strip only loads a wedge that reaches it") {
  SoilParams soil;
  const double P = 8000.0, bin = 0.05;
  SurchargeProfile uniform;
  uniform.bin = bin;
  for (int k = 0; k <= 200; ++k) uniform.cumulative.push_back(P * bin * k);  // 10 m of it
  for (double rho_deg : {45.0, 60.0, 90.0}) {
    CAPTURE(rho_deg);
    WedgeInput a = wedgeDeg(5, rho_deg, 0.4, 0.0), b = a;
    a.q_pressure = P;
    b.profile = &uniform;
    const FeeResult ra = staticWedge(soil, a), rb = staticWedge(soil, b);
    CHECK(relErr(rb.force_per_width, ra.force_per_width) < 1e-9);
    CHECK(std::abs(rb.beta - ra.beta) < 1e-7);
    CHECK(relErr(rb.Q, ra.Q) < 1e-7);
  }
  // All the load beyond any reasonable wedge (a pile 20-21 m away): F as without it.
  SurchargeProfile far;
  far.bin = 1.0;
  for (int k = 0; k <= 21; ++k) far.cumulative.push_back(k <= 20 ? 0.0 : 1e5);
  WedgeInput c = wedgeDeg(0, 60, 0.4, 0.0), c0 = c;
  c.profile = &far;
  const FeeResult rc = staticWedge(soil, c), rc0 = staticWedge(soil, c0);
  CHECK(relErr(rc.force_per_width, rc0.force_per_width) < 1e-9);
  CHECK(rc.Q == 0.0);
}

TEST_CASE("terracut fee --q_pressure: Rankine closed form, Q at the optimum in the JSON") {
  const double d = 0.5, P = 10000.0;
  int code = -1;
  const std::string out = runFee("--rho_deg 90 --depth 0.5 --delta_deg 0 --v_bw -1 --q_pressure 10000", &code);
  REQUIRE(code == 0);
  const nlohmann::json j = nlohmann::json::parse(out);
  const double phi = 35 * kDeg, gamma = 17658.0;
  const double F = (0.5 * gamma * d * d + P * d) * kp(phi);
  CHECK(relErr(j["force_per_width"].get<double>(), F) < 1e-9);
  CHECK(j["beta_deg"].get<double>() == doctest::Approx(45.0 - 17.5).scale(0).epsilon(1e-6));
  CHECK(relErr(j["Q"].get<double>(), P * d / std::tan((45.0 - 17.5) * kDeg)) < 1e-7);
  CHECK(j["inputs"]["q_pressure"].get<double>() == P);
}

// ---- item 3: application point per term -------------------------------------------------

TEST_CASE("application point: Rankine pressure K (gamma z + P) has its resultant at the closed-form height") {
  SoilParams soil;
  soil.delta = 0.0;
  const double d = 0.8;
  for (double P : {0.0, 5000.0, 50000.0}) {
    CAPTURE(P);
    WedgeInput in = wedgeDeg(0, 90, d, 0.0);
    in.q_pressure = P;
    const FeeResult r = staticWedge(soil, in);
    // Moment about the tip of K (gamma z + P) (d - z) over z in [0, d], over the force:
    // (gamma d^3 / 6 + P d^2 / 2) / (gamma d^2 / 2 + P d), from the tip.
    const double lever = (soil.gamma * d * d * d / 6 + P * d * d / 2) / (soil.gamma * d * d / 2 + P * d);
    CHECK(relErr(r.lever_fraction * submergedToolLength(in), lever) < 1e-9);
  }
  // Cohesionless, no surcharge, any wedge: the weight term alone, a third of the way up.
  SoilParams s2;
  for (double rho_deg : {40.0, 60.0, 100.0}) {
    const FeeResult r = staticWedge(s2, wedgeDeg(10, rho_deg, 0.5, 0.0));
    REQUIRE_FALSE(r.singular);
    CHECK(std::abs(r.lever_fraction - 1.0 / 3.0) < 1e-12);
  }
  // Cohesion only (gamma = 0): uniform, half way.
  SoilParams s3;
  s3.gamma = 0.0;
  s3.c = 5000.0;
  CHECK(std::abs(staticWedge(s3, wedgeDeg(0, 60, 0.5, 0.0)).lever_fraction - 0.5) < 1e-12);
}

namespace {
using namespace terracut::test;
constexpr double kDx = 0.05;

/// A 1 m plate at `rake` cut `depth` deep into flat ground, 8 steps of 0.01 m along +x
/// (as tests/cutting/test_cutting_model.cpp's FlatCut).
struct Flat {
  PlateCut cut;
  Flat(double rake, double depth)
      : cut(*makePlaneTerrain(0.0),
            Vec3(-0.3 - (depth + 0.4) / std::tan(std::max(rake, deg(30))), -0.7, -depth - 0.3),
            Vec3(1.8, 0.7, 0.45), kDx, 1.0, (depth + 0.4) / std::sin(rake), 0.05) {
    cut.place(platePose(rake, Vec3(0, 0, -depth)));
    cut.move(Vec3(0.08, 0, 0), 8);
  }
};
}  // namespace

TEST_CASE("vertical blade, cohesionless flat ground: moment about the cutting edge = normal x d / 3") {
  const double d = 0.5;
  Flat f(deg(90), d);
  SoilParams soil;
  CuttingModel model(soil, CuttingConfig{}, *f.cut.tool);
  const CuttingResult r = model.evaluate(*f.cut.grid, f.cut.last, f.cut.input(Vec3(1, 0, 0)));
  REQUIRE(r.slices_active == 10);
  // About each slice's cutting edge (its tip on the tool line), along the width axis w.
  double moment = 0.0;
  for (const SliceRecord& s : r.slices) {
    if (!s.active) continue;
    moment += (s.application_point - s.tip).cross(s.force).dot(r.width_axis);
  }
  const double expected = r.normal * d / 3.0;
  MESSAGE("moment about the edge " << std::abs(moment) << " N m, normal x d / 3 = " << expected
          << " N m (half way would be " << r.normal * d / 2 << ")");
  // 3%: the slices' depth is within dx / 4 of d (2.5%).
  CHECK(std::abs(std::abs(moment) - expected) < 0.03 * expected);
}

TEST_CASE("3D path: a prescribed uniform load profile on every slice gives width x the 2D --q_pressure force") {
  const double d = 0.5, P = 6000.0, bin = 0.05;
  Flat f(deg(60), d);
  SoilParams soil;
  CuttingModel model(soil, CuttingConfig{}, *f.cut.tool);
  SurchargeProfile uniform;
  uniform.bin = bin;
  for (int k = 0; k <= 80; ++k) uniform.cumulative.push_back(P * bin * k);  // 4 m
  std::map<int, SurchargeProfile> profiles;
  for (int k = -10; k < 10; ++k) profiles[k] = uniform;
  CuttingStepInput in = f.cut.input(Vec3(1, 0, 0));
  in.surcharge_profile = &profiles;
  const CuttingResult r = model.evaluate(*f.cut.grid, f.cut.last, in);
  REQUIRE(r.slices_active == 10);
  WedgeInput w2 = wedgeDeg(0, 60, d, 0.0);
  w2.q_pressure = P;
  const FeeResult ref = solveFeeWithVelocity(soil, w2, Vec2(1, 0), -1.0, VelocityBeta::Static);
  const double expected = 1.0 * ref.normal_per_width;
  MESSAGE("3D normal " << r.normal << " N, 2D x width " << expected << " N");
  CHECK(relErr(r.normal, expected) < 0.03);
  for (const SliceRecord& s : r.slices)
    if (s.active) CHECK(relErr(s.Q, P * s.depth * (1 / std::tan(s.rho) + 1 / std::tan(s.beta))) < 1e-6);
}

// ---- item 4: the velocity decomposition's beta -------------------------------------------

namespace {
/// b of v = a i_w + b i_b by hand (Cramer's rule on the 2 x 2 system [i_w i_b] (a, b) = v).
void decompose(const Vec2& v, double alpha, double rho, double beta, double* a, double* b) {
  const Vec2 iw(std::cos(alpha + beta), std::sin(alpha + beta));
  const Vec2 ib(std::cos(alpha - rho + terracut::test::kPi), std::sin(alpha - rho + terracut::test::kPi));
  const double det = iw.x() * ib.y() - ib.x() * iw.y();
  *a = (v.x() * ib.y() - ib.x() * v.y()) / det;
  *b = (iw.x() * v.y() - v.x() * iw.y()) / det;
}
}  // namespace

TEST_CASE("velocity_beta static / previous / fixed_point: the 2D c1 check (rho 60 deg, velocity at 50 deg)") {
  const WedgeInput in = wedgeDeg(0, 60, 0.5, 0.0);
  // The velocity 50 deg above the horizontal (an edge sweeping up, as the excavator's after
  // its boom stops): with the fixed point the failure plane turns along it, v_bw . i_b ~ 0 and
  // delta' ~ -6 to -7 deg whatever c1 (issue 12: -5.9, -6.8, -6.9 deg).
  const Vec2 v(std::cos(50 * kDeg), std::sin(50 * kDeg));
  for (double c1 : {10.0, 100.0, 1000.0}) {
    CAPTURE(c1);
    SoilParams soil;
    soil.c1 = c1;
    const FeeResult st = solveFeeWithVelocity(soil, in, v, -1.0, VelocityBeta::Static);
    const FeeResult fp = solveFeeWithVelocity(soil, in, v, -1.0, VelocityBeta::FixedPoint);
    // Static: decomposed once with the static wedge's beta, delta' = tanh(-c1 b) delta.
    const double beta_s = staticWedge(soil, in).beta;
    double a = 0, b = 0;
    decompose(v, in.alpha, in.rho, beta_s, &a, &b);
    CHECK(std::abs(st.beta_velocity - beta_s) < 1e-12);
    CHECK(std::abs(st.v_bw - b) < 1e-12);
    CHECK(std::abs(st.v_w - a) < 1e-12);
    CHECK(std::abs(st.delta_eff - std::tanh(-c1 * b) * soil.delta) < 1e-12);
    // The wedge is then solved with that delta': same as solveFee with that v_bw.
    CHECK(std::abs(st.force_per_width - solveFee(soil, in, b).force_per_width) < 1e-9 * st.force_per_width);
    // Fixed point: consistent, and delta' fixed by geometry (within 1.5 deg of -6.5 deg).
    CHECK(std::abs(fp.beta - fp.beta_velocity) < 1e-8);
    CHECK(std::abs(fp.delta_eff / kDeg + 6.5) < 1.5);
    MESSAGE("c1 " << c1 << ": static delta' " << st.delta_eff / kDeg << " deg (v_bw " << st.v_bw
                  << " m/s), fixed point " << fp.delta_eff / kDeg << " deg (v_bw " << fp.v_bw << " m/s)");
    // Previous: decomposes with the given beta.
    const double beta_p = 0.3;
    const FeeResult pr = solveFeeWithVelocity(soil, in, v, beta_p, VelocityBeta::Previous);
    decompose(v, in.alpha, in.rho, beta_p, &a, &b);
    CHECK(std::abs(pr.v_bw - b) < 1e-12);
    CHECK(std::abs(pr.delta_eff - std::tanh(-c1 * b) * soil.delta) < 1e-12);
    // ... and falls back to the static beta without a history.
    CHECK(solveFeeWithVelocity(soil, in, v, -1.0, VelocityBeta::Previous).delta_eff == st.delta_eff);
  }
}

TEST_CASE("velocity_beta names round-trip, anything else is an error naming the key") {
  for (VelocityBeta m : {VelocityBeta::Static, VelocityBeta::Previous, VelocityBeta::FixedPoint})
    CHECK(parseVelocityBeta(velocityBetaName(m), "k") == m);
  CHECK_THROWS_WITH(parseVelocityBeta("fixed", "cutting.velocity_beta"),
                    doctest::Contains("cutting.velocity_beta"));
}

// ---- item 5: retreating and sliding slices ---------------------------------------------

TEST_CASE("approach gate: no passive force when the slice does not push into the soil, no jump at a = 0") {
  SoilParams soil;
  soil.ca = 3000.0;
  const WedgeInput in = wedgeDeg(0, 60, 0.4, 0.0);
  const Vec2 ib = toolLineUp(in.alpha, in.rho);
  // Pulled back (-h), sliding up along its own plane (+i_b), pushing forward (+h).
  const FeeResult back = gateOnApproach(solveFeeWithVelocity(soil, in, Vec2(-1, 0), -1.0, VelocityBeta::Static), soil.c1);
  CHECK(back.passive_gate == 0.0);
  CHECK(back.normal_per_width == 0.0);
  // Adhesion where the blade drags soil is kept: c_a' d / sin rho along i_b.
  CHECK(std::abs(back.tangential_per_width - back.ca_eff * in.depth / std::sin(in.rho)) < 1e-9);
  const FeeResult slide = gateOnApproach(solveFeeWithVelocity(soil, in, ib, -1.0, VelocityBeta::Static), soil.c1);
  CHECK(std::abs(slide.v_w) < 1e-12);  // along i_b exactly: a = 0
  CHECK(slide.normal_per_width == 0.0);
  const FeeResult fwd0 = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1.0, VelocityBeta::Static);
  const FeeResult fwd = gateOnApproach(fwd0, soil.c1);
  CHECK(fwd.passive_gate == doctest::Approx(std::tanh(soil.c1 * fwd0.v_w)).scale(0).epsilon(1e-12));
  CHECK(fwd.passive_gate > 0.9999);
  // Continuity: a small approach speed a gives a small gate ~ c1 a.
  const Vec2 tiny = ib + 1e-5 * Vec2(1, 0);
  const FeeResult t = gateOnApproach(solveFeeWithVelocity(soil, in, tiny, -1.0, VelocityBeta::Static), soil.c1);
  CHECK(t.v_w > 0.0);
  CHECK(t.passive_gate == doctest::Approx(std::tanh(soil.c1 * t.v_w)).scale(0).epsilon(1e-12));
  CHECK(t.passive_gate < 1e-2);
}

TEST_CASE("3D: a blade pulled straight back feels no passive force, with the gate off (dynamic tool) it does") {
  Flat f(deg(60), 0.4);
  SoilParams soil;
  CuttingModel model(soil, CuttingConfig{}, *f.cut.tool);
  CuttingStepInput in = f.cut.input(Vec3(-1, 0, 0));
  const CuttingResult gated = model.evaluate(*f.cut.grid, f.cut.last, in);
  REQUIRE(gated.slices_active == 10);
  CHECK(gated.normal == 0.0);
  CHECK(gated.force.norm() == 0.0);  // no adhesion in the default soil
  in.gate_approach = false;
  const CuttingResult held = model.evaluate(*f.cut.grid, f.cut.last, in);
  CHECK(held.normal > 0.0);
}

// ---- item 5: a dynamic tool at rest meets the resistance of the direction it is pushed ----

TEST_CASE("incipient velocity: an attempted motion below kIncipientArgument / c1 keeps its direction at that speed") {
  const double vr = incipientSpeed(100.0);
  CHECK(vr == doctest::Approx(0.1).scale(0).epsilon(1e-15));  // 10 / (100 s/m)
  const Vec2 dir = Vec2(3, -4).normalized();
  for (double s : {1e-12, 1e-6, 0.01, 0.0999}) {
    CAPTURE(s);
    CHECK((incipientVelocity(s * dir, 100.0) - vr * dir).norm() < 1e-15);
  }
  CHECK(incipientVelocity(0.5 * dir, 100.0) == 0.5 * dir);  // above: unchanged
  CHECK(incipientVelocity(Vec2::Zero(), 100.0) == Vec2::Zero());  // nothing attempted
  CHECK(incipientVelocity(1e-6 * dir, 0.0) == 1e-6 * dir);        // c1 = 0: no velocity effect
  // Continuous in the speed at the incipient speed itself.
  CHECK((incipientVelocity(vr * (1 - 1e-12) * dir, 100.0) - incipientVelocity(vr * (1 + 1e-12) * dir, 100.0)).norm() <
        1e-12);
}

TEST_CASE("dynamic tool at rest: the FEE along the attempted motion equals a kinematic tool's moving slowly that way") {
  // The 60 deg plate 0.3 m deep in flat ground. "At rest": actual velocity 0, the attempted
  // motion (docs/wedge_physics.md "A dynamic tool at rest") 1e-4 m/s along +x (dt times the
  // free acceleration of a heavy tool). Reference: the same pose evaluated as a kinematic tool
  // moving along +x at 0.1 m/s (the incipient speed: the same Eq. 3 input), 0.05 m/s and 1 m/s.
  Flat f(deg(60), 0.3);
  SoilParams soil;
  auto evaluate = [&](const CuttingStepInput& in) {
    CuttingModel model(soil, CuttingConfig{}, *f.cut.tool);
    return model.evaluate(*f.cut.grid, f.cut.last, in);
  };
  CuttingStepInput rest = f.cut.input(Vec3::Zero());
  rest.gate_approach = false;
  rest.attempted = true;
  rest.attempted_velocity = Vec3(1e-4, 0, 0);
  const CuttingResult r = evaluate(rest);
  REQUIRE(r.slices_active == 10);
  for (const SliceRecord& s : r.slices) {
    CHECK(s.velocity.norm() == 0.0);        // the record keeps the actual motion
    CHECK(s.wedge_velocity.norm() == 0.0);  // and so does the wedge (spawn) velocity
  }
  const double F = r.force.norm();
  for (double speed : {0.1, 0.05, 1.0}) {
    CAPTURE(speed);
    const CuttingResult k = evaluate(f.cut.input(Vec3(speed, 0, 0)));
    REQUIRE(k.slices_active == 10);
    const double tol = speed == 0.1 ? 1e-6 : 0.02;  // 0.05 m/s: tanh(c1 b) 0.98 (delta' 19.6 deg)
    MESSAGE("at rest |F| " << F << " N, delta' " << r.delta_eff_mean / kDeg << " deg; kinematic at " << speed
                           << " m/s: |F| " << k.force.norm() << " N, delta' " << k.delta_eff_mean / kDeg << " deg");
    CHECK(relErr(F, k.force.norm()) < tol);
    CHECK((r.force - k.force).norm() < tol * F);
  }
  // Before issue 12 item 5 the tool at rest was evaluated at v = 0: Eq. 3 gives delta' = 0 and
  // the wedge of a frictionless blade, a smaller force than the one its drive must overcome.
  CuttingStepInput zero = f.cut.input(Vec3::Zero());
  zero.gate_approach = false;
  const CuttingResult z = evaluate(zero);
  CHECK(std::abs(z.delta_eff_mean) < 1e-12);
  CHECK(z.force.norm() < 0.9 * F);
  MESSAGE("evaluated at v = 0 instead: |F| " << z.force.norm() << " N");
  // Continuous in the attempted speed (no jump between "at rest" and "moving slowly") and
  // never NaN. An attempt of exactly 0 (the drive balances the loads) has no direction: Eq. 3
  // at v = 0; the motor's halting load is 0 then, so the bound does not act.
  double previous = F;
  for (int i = 1; i <= 60; ++i) {
    const double s = 0.005 * i;
    CAPTURE(s);
    rest.attempted_velocity = Vec3(s, 0, 0);
    const CuttingResult q = evaluate(rest);
    REQUIRE(std::isfinite(q.force.norm()));
    CHECK(relErr(q.force.norm(), previous) < 2e-3);
    previous = q.force.norm();
  }
  rest.attempted_velocity = Vec3::Zero();
  CHECK(std::isfinite(evaluate(rest).force.norm()));
}
