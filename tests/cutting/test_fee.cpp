// FEE (cutting/fee.h) against closed forms: Rankine and Coulomb passive limits, McKyes'
// (1985) form of the N-factors, the slice geometry of docs/model.md section 3, the force vector of docs/model.md section 5 and
// the velocity fixed point of Eq. 3.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "cutting/fee.h"
#include "cutting/fee_detail.h"
#include "fee_test_helpers.h"

using namespace terracut;

namespace {

using test::kDeg;
using test::kPi;

double rel(double a, double b) { return std::fabs(a - b) / std::max(std::fabs(b), 1e-300); }

SoilParams soilWith(double phi_deg, double delta_deg, double gamma, double c, double ca) {
  SoilParams s;
  s.phi = phi_deg * kDeg;
  s.delta = delta_deg * kDeg;
  s.gamma = gamma;
  s.c = c;
  s.ca = ca;
  s.k_sing = 1e12;  // keep the cap out of the closed-form checks
  return s;
}

WedgeInput wedge(double alpha_deg, double rho_deg, double d, double Q) {
  return test::wedgeDeg(alpha_deg, rho_deg, d, Q);
}

// v_bw . i_b = -1 m/s with c1 = 100: tanh(100) == 1 in double, so delta' = delta exactly.
constexpr double kStatic = -1.0;

}  // namespace

TEST_CASE("slice geometry: unit vectors of docs/model.md section 3") {
  const Vec2 ib = toolLineUp(0.0, 60 * kDeg), n = toolFrontNormal(0.0, 60 * kDeg);
  CHECK(ib.x() == doctest::Approx(-0.5).scale(0).epsilon(1e-15));
  CHECK(ib.y() == doctest::Approx(std::sqrt(3.0) / 2).scale(0).epsilon(1e-15));
  CHECK(n.x() == doctest::Approx(std::sqrt(3.0) / 2).scale(0).epsilon(1e-15));
  CHECK(n.y() == doctest::Approx(0.5).scale(0).epsilon(1e-15));
  for (double alpha : {-0.7, 0.0, 0.3})
    for (double rho : {0.2, 1.0, 2.5}) {
      CHECK(std::fabs(toolLineUp(alpha, rho).dot(toolFrontNormal(alpha, rho))) < 1e-15);
      // The angle from L (direction alpha) to the tool line, inside the soil, is rho.
      const Vec2 L(std::cos(alpha), std::sin(alpha));
      CHECK(std::acos(-L.dot(toolLineUp(alpha, rho))) == doctest::Approx(rho).scale(0).epsilon(1e-12));
      const Vec2 iw = failurePlaneUp(alpha, 0.4);
      CHECK(std::acos(L.dot(iw)) == doctest::Approx(0.4).scale(0).epsilon(1e-12));
    }
}

TEST_CASE("Rankine passive: rho = 90, alpha = 0, delta = 0") {
  // Vertical smooth wall, horizontal surface: beta = 45 - phi/2, N_gamma = Kp/2,
  // N_c = 2 sqrt(Kp), Kp = tan^2(45 + phi/2). The paper's Q is a force per width on the
  // wedge top, not a pressure: N_Q = sin(phi+beta)/cos(phi+beta) = tan(45 + phi/2) = sqrt(Kp),
  // and Q N_Q = q d Kp with q = Q / (d cot beta) the equivalent surface pressure (Rankine's
  // surcharge term). Q = 0 here, so that the wedge angle is the Rankine one.
  for (double phi_deg : {20.0, 30.0, 35.0, 40.0}) {
    CAPTURE(phi_deg);
    const SoilParams soil = soilWith(phi_deg, 0.0, 17658.0, 12000.0, 0.0);
    const WedgeInput in = wedge(0.0, 90.0, 1.3, 0.0);
    const FeeResult r = solveFee(soil, in, kStatic);
    const double phi = phi_deg * kDeg;
    const double Kp = std::pow(std::tan(kPi / 4 + phi / 2), 2);
    const double beta = kPi / 4 - phi / 2;
    CHECK(rel(r.beta, beta) < 1e-12);
    CHECK(rel(r.N_gamma, Kp / 2) < 1e-12);
    CHECK(rel(r.N_c, 2 * std::sqrt(Kp)) < 1e-12);
    CHECK(rel(r.N_Q, std::sqrt(Kp)) < 1e-12);
    CHECK(rel(r.N_Q * (in.depth / std::tan(r.beta)) / in.depth, Kp) < 1e-12);  // q d Kp form
    CHECK(rel(r.force_per_width, 17658.0 * 1.69 * Kp / 2 + 2 * 12000.0 * 1.3 * std::sqrt(Kp)) < 1e-12);
    CHECK(r.normal_per_width == doctest::Approx(r.force_per_width).scale(0).epsilon(1e-15));
    CHECK_FALSE(r.singular);
    CHECK_FALSE(r.clamped_negative);
  }
}

TEST_CASE("Coulomb passive: rho = 90, alpha = 0, wall friction delta") {
  // Planar trial wedges behind a vertical wall with friction delta (the resultant inclined by
  // delta below the normal on the wedge, as in Figure 1-a): the minimum of
  // F/(gamma d^2) = cot(b) sin(phi+b) / (2 cos(delta+phi+b)) is Coulomb's passive coefficient
  //   Kp = cos^2 phi / (cos delta (1 - sqrt(sin(phi+delta) sin phi / cos delta))^2),
  // with F = gamma d^2 Kp / 2 the RESULTANT (what Eq. 1 gives). Its normal (horizontal)
  // component F cos delta = gamma d^2 Kh / 2 with Kh = cos^2 phi / (1 - sqrt(...))^2, so
  // N_gamma = Kh / (2 cos delta). The critical angle solves d ln F / db = 0, i.e.
  //   sin(2b + 2phi + delta) - sin(delta) = cos(delta) sin(2b).
  for (double phi_deg : {20.0, 30.0, 35.0, 40.0})
    for (double frac : {0.25, 0.5, 2.0 / 3.0, 1.0}) {
      const double delta_deg = frac * phi_deg;
      CAPTURE(phi_deg);
      CAPTURE(delta_deg);
      const SoilParams soil = soilWith(phi_deg, delta_deg, 17658.0, 0.0, 0.0);
      const FeeResult r = solveFee(soil, wedge(0.0, 90.0, 0.8, 0.0), kStatic);
      const double phi = phi_deg * kDeg, delta = delta_deg * kDeg;
      const double root = 1 - std::sqrt(std::sin(phi + delta) * std::sin(phi) / std::cos(delta));
      const double Kh = std::pow(std::cos(phi), 2) / (root * root);
      CHECK(rel(r.N_gamma, Kh / (2 * std::cos(delta))) < 1e-12);
      CHECK(rel(r.normal_per_width, 17658.0 * 0.64 * Kh / 2) < 1e-12);
      const double b = r.beta;
      CHECK(std::fabs(std::sin(2 * b + 2 * phi + delta) - std::sin(delta) - std::cos(delta) * std::sin(2 * b)) <
            1e-13);
      CHECK(r.delta_eff == doctest::Approx(delta).scale(0).epsilon(1e-15));
    }
}

namespace {
// McKyes (1985), Soil Cutting and Tillage, ch. 4, written independently of Eq. 2 (alpha = 0):
// denominator cos(rho+delta) + sin(rho+delta) cot(beta+phi); his q is a surface pressure
// (N_q multiplies q d), the paper's Q a force, so N_Q(paper) = N_q(McKyes)/(cot rho + cot beta).
struct McKyes {
  double Ng, Nc, Nq, Na;
};
McKyes mckyes(double rho, double phi, double delta, double beta) {
  const double den = std::cos(rho + delta) + std::sin(rho + delta) / std::tan(beta + phi);
  const double cr = 1 / std::tan(rho), cb = 1 / std::tan(beta), cbp = 1 / std::tan(beta + phi);
  return {(cr + cb) / (2 * den), (1 + cb * cbp) / den, (cr + cb) / den, (1 - cr * cbp) / den};
}
}  // namespace

TEST_CASE("Eq. 2 equals McKyes' N-factors at alpha = 0") {
  for (double rho_deg : {15.0, 30.0, 45.0, 60.0, 75.0, 100.0, 115.0})
    for (double beta_deg : {5.0, 15.0, 25.0, 35.0, 45.0}) {
      const double rho = rho_deg * kDeg, beta = beta_deg * kDeg, phi = 32 * kDeg, delta = 17 * kDeg;
      if (delta + rho + phi + beta >= kPi - 0.05) continue;
      CAPTURE(rho_deg);
      CAPTURE(beta_deg);
      const auto p = detail::paperNFactors(0.0, rho, phi, delta, beta);
      const McKyes m = mckyes(rho, phi, delta, beta);
      CHECK(rel(p.N_gamma, m.Ng) < 1e-12);
      CHECK(rel(p.N_c, m.Nc) < 1e-12);
      CHECK(rel(p.N_Q * (1 / std::tan(rho) + 1 / std::tan(beta)), m.Nq) < 1e-12);
      CHECK(std::fabs(p.N_a - m.Na) < 1e-12 * (1 + std::fabs(m.Na)));
    }
}

TEST_CASE("trial wedge argmin agrees with a brute-force minimum of McKyes' F") {
  // Independent minimiser: 20000-point scan, then golden section on the best bracket.
  struct Case {
    double rho_deg, gamma, c, ca, Q, d;
  };
  const std::vector<Case> cases = {{30, 17658, 0, 0, 0, 0.5},    {45, 17658, 5000, 2000, 0, 0.3},
                                   {60, 17658, 0, 0, 3000, 1.0}, {75, 15000, 10000, 0, 500, 0.7},
                                   {110, 17658, 2000, 1000, 0, 0.4}, {20, 19000, 0, 3000, 0, 0.2}};
  const double phi = 30 * kDeg, delta = 20 * kDeg;
  for (const Case& k : cases) {
    CAPTURE(k.rho_deg);
    const double rho = k.rho_deg * kDeg;
    auto F = [&](double b) {
      const McKyes m = mckyes(rho, phi, delta, b);
      const double top = k.d * (1 / std::tan(rho) + 1 / std::tan(b));  // q = Q / top
      return k.gamma * k.d * k.d * m.Ng + k.c * k.d * m.Nc + (k.Q / top) * k.d * m.Nq + k.ca * k.d * m.Na;
    };
    const double bmax = kPi - (delta + rho + phi);
    const int N = 20000;
    int best = 1;
    for (int i = 1; i < N; ++i)
      if (F(bmax * i / N) < F(bmax * best / N)) best = i;
    double a = bmax * (best - 1) / N, b = bmax * (best + 1) / N;
    for (int it = 0; it < 200; ++it) {
      const double x1 = b - 0.618 * (b - a), x2 = a + 0.618 * (b - a);
      if (F(x1) < F(x2)) b = x2; else a = x1;
    }
    SoilParams soil = soilWith(30, 20, k.gamma, k.c, k.ca);
    const FeeResult r = solveFee(soil, wedge(0, k.rho_deg, k.d, k.Q), kStatic);
    CHECK(std::fabs(r.beta - 0.5 * (a + b)) < 1e-6);
    CHECK(rel(r.force_per_width, F(0.5 * (a + b))) < 1e-11);
  }
}

TEST_CASE("singular wedge and the cap") {
  SoilParams soil = soilWith(35, 20, 17658, 0, 0);
  soil.k_sing = 2e5;
  soil.nominal_depth = 0.5;
  // delta + rho + phi >= pi: no interval.
  const FeeResult s = solveFee(soil, wedge(0, 130, 0.3, 0), kStatic);
  CHECK(s.singular);
  CHECK(s.force_per_width == doctest::Approx(2e5 * 0.3 / 0.5).scale(0).epsilon(1e-15));
  CHECK(s.beta == 0.0);
  // Just inside the interval the FEE force is huge and the cap is used as well.
  const FeeResult n = solveFee(soil, wedge(0, 124.99, 0.3, 0), kStatic);
  CHECK(n.singular);
  CHECK(n.force_per_width == doctest::Approx(2e5 * 0.3 / 0.5).scale(0).epsilon(1e-15));
  CHECK(n.beta > 0.0);
  // The same geometry pulled out (delta' = -delta) has a wedge again.
  const FeeResult p = solveFee(soil, wedge(0, 124.99, 0.3, 0), 1.0);
  CHECK_FALSE(p.singular);
  CHECK(p.delta_eff == doctest::Approx(-soil.delta).scale(0).epsilon(1e-15));
  // d <= 0: nothing.
  const FeeResult z = solveFee(soil, wedge(0, 60, 0.0, 100), kStatic);
  CHECK_FALSE(z.active);
  CHECK(z.force_per_width == 0.0);
  CHECK(toolForcePerWidth(z, wedge(0, 60, 0.0, 100)).norm() == 0.0);
}

TEST_CASE("negative F from strong adhesion at small rho is clamped") {
  // rho -> 0: gamma d^2 cot(rho) sin(phi+beta)/2 and -c_a d cos(phi+beta)/sin(rho) both grow
  // like 1/rho; with c_a > gamma d sin(phi+beta) / (2 cos(phi+beta)) the model gives F < 0.
  SoilParams soil = soilWith(30, 20, 17658, 0, 50000);
  const FeeResult r = solveFee(soil, wedge(0, 3, 0.2, 0), kStatic);
  CHECK(r.clamped_negative);
  CHECK(r.force_per_width == 0.0);
  CHECK(std::isfinite(r.tangential_per_width));
}

TEST_CASE("Eq. 3: delta' and c_a' from v_bw . i_b") {
  SoilParams soil = soilWith(35, 20, 17658, 0, 3000);
  const WedgeInput in = wedge(0, 60, 0.5, 0);
  const FeeResult up = solveFee(soil, in, 1.0), down = solveFee(soil, in, -1.0), zero = solveFee(soil, in, 0.0);
  CHECK(up.delta_eff == doctest::Approx(-soil.delta).scale(0).epsilon(1e-15));
  CHECK(down.delta_eff == doctest::Approx(soil.delta).scale(0).epsilon(1e-15));
  CHECK(zero.delta_eff == 0.0);
  CHECK(zero.ca_eff == 0.0);
  const FeeResult half = solveFee(soil, in, -0.005);
  CHECK(half.delta_eff == doctest::Approx(std::tanh(0.5) * soil.delta).scale(0).epsilon(1e-15));
  CHECK(half.ca_eff == doctest::Approx(std::tanh(0.5) * 3000).scale(0).epsilon(1e-15));
  // Tangential force: with the wedge sliding up the blade (down = v_bw . i_b < 0) friction
  // and adhesion pull the tool up (+i_b); pulled out, they act down.
  CHECK(down.tangential_per_width > 0.0);
  CHECK(up.tangential_per_width < 0.0);
}

TEST_CASE("force vector on the tool (docs/model.md section 5)") {
  SoilParams soil = soilWith(35, 20, 17658, 1000, 2000);
  for (double rho_deg : {40.0, 60.0, 90.0}) {
    CAPTURE(rho_deg);
    const WedgeInput in = wedge(0, rho_deg, 0.6, 200);
    const FeeResult r = solveFee(soil, in, kStatic);
    const Vec2 f = toolForcePerWidth(r, in);
    const double rho = in.rho, dl = r.delta_eff, A = r.ca_eff * in.depth / std::sin(rho);
    // Definition: -(F (cos d' n - sin d' i_b) - A i_b).
    const Vec2 n = toolFrontNormal(0, rho), ib = toolLineUp(0, rho);
    const Vec2 expect = -(r.force_per_width * (std::cos(dl) * n - std::sin(dl) * ib) - A * ib);
    CHECK((f - expect).norm() < 1e-9 * expect.norm());
    CHECK(-f.dot(n) == doctest::Approx(r.normal_per_width).scale(0).epsilon(1e-13));
    CHECK(f.dot(ib) == doctest::Approx(r.tangential_per_width).scale(0).epsilon(1e-13));
    // Flat ground: horizontal resistance F sin(rho + delta') + A cos(rho).
    CHECK(-f.x() == doctest::Approx(r.force_per_width * std::sin(rho + dl) + A * std::cos(rho)).scale(0).epsilon(1e-13));
    CHECK(submergedToolLength(in) == doctest::Approx(0.6 / std::sin(rho)).scale(0).epsilon(1e-15));
  }
}

TEST_CASE("reciprocal basis decomposition") {
  for (double alpha : {-0.4, 0.0, 0.5})
    for (double rho : {0.3, 1.0, 2.0})
      for (double beta : {0.1, 0.6, 1.0}) {
        const Vec2 v(0.7, -0.3);
        const double b = bladeWedgeSpeed(v, alpha, rho, beta);
        const Vec2 rest = v - b * toolLineUp(alpha, rho);  // must be parallel to i_w
        const Vec2 iw = failurePlaneUp(alpha, beta);
        CHECK(std::fabs(rest.x() * iw.y() - rest.y() * iw.x()) < 1e-14);
      }
  // i_w parallel to i_b (beta = pi - rho): orthogonal projection, finite.
  const double rho = 1.0, beta = kPi - rho;
  const Vec2 v(1.0, 0.2);
  const double b = bladeWedgeSpeed(v, 0.0, rho, beta);
  CHECK(std::isfinite(b));
  CHECK(b == doctest::Approx(v.dot(toolLineUp(0.0, rho))).scale(0).epsilon(1e-15));
}

TEST_CASE("velocity fixed point: converges and is a true fixed point") {
  // Horizontal motion on flat ground is the paper's static case (wedge slides up the blade).
  SoilParams soil = soilWith(35, 20, 17658, 500, 1000);
  const WedgeInput flat = wedge(0, 60, 0.5, 100);
  const FeeResult s = solveFeeWithVelocity(soil, flat, Vec2(1.0, 0.0), 0.0);
  const FeeResult ref = solveFee(soil, flat, kStatic);
  CHECK(s.velocity_converged);
  CHECK(s.v_bw < 0.0);
  CHECK(s.beta == doctest::Approx(ref.beta).scale(0).epsilon(1e-12));
  CHECK(s.force_per_width == doctest::Approx(ref.force_per_width).scale(0).epsilon(1e-12));

  int cases = 0, max_solves = 0;
  double worst = 0.0;
  for (double alpha_deg : {-20.0, 0.0, 25.0})
    for (double rho_deg : {30.0, 60.0, 90.0, 110.0})
      for (double speed : {1e-4, 1e-3, 3e-3, 1e-2, 0.1, 1.0, 5.0})
        for (int k = 0; k < 36; ++k) {
          const double th = 2 * kPi * k / 36;
          const Vec2 v = speed * Vec2(std::cos(th), std::sin(th));
          const WedgeInput in = wedge(alpha_deg, rho_deg, 0.5, 100);
          for (double guess : {0.0, 0.3}) {
            const FeeResult r = solveFeeWithVelocity(soil, in, v, guess);
            CAPTURE(alpha_deg);
            CAPTURE(rho_deg);
            CAPTURE(speed);
            CAPTURE(th);
            REQUIRE(r.velocity_converged);
            // True fixed point: re-solving with b from the returned beta returns that beta.
            // The map's local gain G = |dB/dbeta| (up to ~1e3 near b = 0 for |v| = 5 m/s)
            // amplifies what is left of the root: the residual bound is 1e-9 max(1, G).
            auto B = [&](double beta) {
              return solveFee(soil, in, bladeWedgeSpeed(v, in.alpha, in.rho, beta)).beta;
            };
            const FeeResult again = solveFee(soil, in, bladeWedgeSpeed(v, in.alpha, in.rho, r.beta));
            const double h = 1e-7, G = std::fabs(B(r.beta + h) - B(r.beta - h)) / (2 * h);
            const double resid = std::fabs(again.beta - r.beta);
            worst = std::max(worst, resid / std::max(1.0, G));
            CHECK(resid < 1e-9 * std::max(1.0, G));
            CHECK(std::fabs(again.force_per_width - r.force_per_width) <=
                  1e-7 * (1.0 + r.force_per_width));
            max_solves = std::max(max_solves, r.velocity_iterations);
            ++cases;
          }
        }
  MESSAGE("fixed point: " << cases << " cases, worst residual / max(1, G) " << worst << " rad, max solves " << max_solves);
}

TEST_CASE("input validation throws terracut::Error") {
  SoilParams soil;
  CHECK_THROWS_AS(solveFee(soil, wedge(0, 0, 0.5, 0), 0.0), Error);
  CHECK_THROWS_AS(solveFee(soil, wedge(0, 180, 0.5, 0), 0.0), Error);
  CHECK_THROWS_AS(solveFee(soil, wedge(0, 60, NAN, 0), 0.0), Error);
  CHECK_THROWS_AS(solveFee(soil, wedge(0, 60, 0.5, 0), INFINITY), Error);
  soil.nominal_depth = 0.0;
  CHECK_THROWS_AS(solveFee(soil, wedge(0, 60, 0.5, 0), 0.0), Error);
  soil = SoilParams{};
  soil.phi = -0.1;
  CHECK_THROWS_AS(solveFee(soil, wedge(0, 60, 0.5, 0), 0.0), Error);
  CHECK_THROWS_AS(solveFeeWithVelocity(SoilParams{}, wedge(0, 60, 0.5, 0), Vec2(NAN, 0), 0), Error);
}

TEST_CASE("a saturated velocity factor reuses the static wedge: every field equals a fresh solve") {
  // solveFeeWithVelocity solves the static wedge first (Static mode, and FixedPoint without a
  // guess); a later solve whose factor tanh(-c1 b) is exactly 1 is that wedge with v_bw = b
  // (fee.cpp, VelocitySolver::at). It must equal solveFee(b) field by field, bit for bit.
  const SoilParams soil = soilWith(35, 20, 17658, 500, 1000);
  int saturated = 0;
  for (double alpha_deg : {-15.0, 0.0, 20.0})
    for (double rho_deg : {45.0, 60.0, 90.0})
      for (double speed : {0.05, 1.0, 3.0})
        for (VelocityBeta mode : {VelocityBeta::Static, VelocityBeta::FixedPoint}) {
          CAPTURE(alpha_deg);
          CAPTURE(rho_deg);
          CAPTURE(speed);
          const WedgeInput in = wedge(alpha_deg, rho_deg, 0.5, 100);
          const FeeResult r = solveFeeWithVelocity(soil, in, Vec2(speed, 0.0), 0.0, mode);
          if (std::tanh(-soil.c1 * r.v_bw) != 1.0) continue;
          ++saturated;
          const FeeResult f = solveFee(soil, in, r.v_bw);
          CHECK(r.v_bw == f.v_bw);
          CHECK(r.beta == f.beta);
          CHECK(r.force_per_width == f.force_per_width);
          CHECK(r.normal_per_width == f.normal_per_width);
          CHECK(r.tangential_per_width == f.tangential_per_width);
          CHECK(r.delta_eff == f.delta_eff);
          CHECK(r.ca_eff == f.ca_eff);
          CHECK(r.N_gamma == f.N_gamma);
          CHECK(r.N_c == f.N_c);
          CHECK(r.N_Q == f.N_Q);
          CHECK(r.N_a == f.N_a);
          CHECK(r.Q == f.Q);
          CHECK(r.wedge_length == f.wedge_length);
          CHECK(r.lever_fraction == f.lever_fraction);
          CHECK(r.weight_share == f.weight_share);
          CHECK(r.singular == f.singular);
          CHECK(r.clamped_negative == f.clamped_negative);
        }
  CHECK(saturated >= 20);  // the regime is exercised (horizontal pushes at c1 = 500 /(m/s))
}
