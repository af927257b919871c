// Properties of the FEE solver over the whole parameter range (docs/model.md section 5): finite, non-negative,
// beta inside its interval, continuity (also across the cap and across v_bw = 0),
// monotonicity, and the sign of the tangential force.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include "cutting/fee.h"
#include "cutting/fee_detail.h"
#include "fee_test_helpers.h"

using namespace terracut;

namespace {

using test::kDeg;
using test::kPi;

struct Combo {
  double c, ca, Q;  ///< [Pa], [Pa], [N/m]
};
const std::vector<Combo> kCombos = {{0, 0, 0}, {10000, 0, 0}, {0, 5000, 0}, {0, 0, 5000}, {20000, 10000, 2000}};

bool finiteResult(const FeeResult& r) {
  return std::isfinite(r.beta) && std::isfinite(r.N_gamma) && std::isfinite(r.N_c) && std::isfinite(r.N_Q) &&
         std::isfinite(r.N_a) && std::isfinite(r.force_per_width) && std::isfinite(r.normal_per_width) &&
         std::isfinite(r.tangential_per_width) && std::isfinite(r.delta_eff) && std::isfinite(r.ca_eff);
}

// Continuity detector. Every neighbouring pair of a sweep whose jump exceeds 1e-6 of the
// local scale is bisected 30 times towards the half with the larger jump. F counts as
// continuous there when the jump at 2^-30 of the step is below 1e-6 of the local scale, or
// still shrinks: at least 8x from 2^-20 to 2^-30 of the step (a Lipschitz function shrinks
// 1024x, a square-root cusp such as alpha -> -phi 32x, a jump 1x). The local scale is
// max(|f_a|, |f_b|, 1e-3 max|f| over the sweep), so that zero crossings are measured against
// the sweep's size. Pairs with an end outside `domain` are skipped.
struct Jump {
  double x = 0.0, size = 0.0;
  bool found = false;
};
Jump findJump(const std::function<double(double)>& f, const std::function<bool(double)>& domain, double lo,
              double hi, int n) {
  std::vector<double> xs(n + 1), fs(n + 1);
  double fmax = 0.0;
  for (int i = 0; i <= n; ++i) {
    xs[i] = lo + (hi - lo) * i / n;
    fs[i] = f(xs[i]);
    fmax = std::max(fmax, std::fabs(fs[i]));
  }
  Jump worst;
  for (int i = 0; i < n; ++i) {
    if (!domain(xs[i]) || !domain(xs[i + 1])) continue;
    auto scale = [&](double p, double q) { return std::max({std::fabs(p), std::fabs(q), 1e-3 * fmax}); };
    if (std::fabs(fs[i + 1] - fs[i]) <= 1e-6 * scale(fs[i], fs[i + 1])) continue;
    double a = xs[i], b = xs[i + 1], Fa = fs[i], Fb = fs[i + 1], j20 = 0.0;
    for (int k = 0; k < 30; ++k) {
      const double m = 0.5 * (a + b), Fm = f(m);
      if (std::fabs(Fm - Fa) > std::fabs(Fb - Fm)) {
        b = m;
        Fb = Fm;
      } else {
        a = m;
        Fa = Fm;
      }
      if (k == 19) j20 = std::fabs(Fb - Fa);
    }
    const double j30 = std::fabs(Fb - Fa), sc = scale(Fa, Fb);
    if (j30 > 1e-6 * sc && j30 > j20 / 8 && j30 / sc > worst.size) worst = {a, j30 / sc, true};
  }
  return worst;
}

SoilParams soilOf(double phi_deg, double delta_deg, const Combo& k) {
  SoilParams s;
  s.phi = phi_deg * kDeg;
  s.delta = delta_deg * kDeg;
  s.c = k.c;
  s.ca = k.ca;
  return s;
}

WedgeInput wedgeOf(double alpha_deg, double rho_deg, double d, double Q) {
  return test::wedgeDeg(alpha_deg, rho_deg, d, Q);
}

// The domain where F is a continuous function of every parameter: the numerator A of
// F = A / sin(delta'+rho+phi+beta) must not go to -inf at beta -> 0 (its 1/beta coefficient
// gamma d^2 sin(alpha+phi)/2 + c d cos(phi) >= 0) nor be negative at beta_max. Outside it
// Eq. 2 has a pole of negative sign: F -> -inf at an end and the minimum drops to the clamp
// (F = 0, clamped_negative) -- for an unstable slope (alpha < -phi) the weight drives the
// wedge, for c_a' < 0 (blade pulled out) strong adhesion can. The jump is the model's; the
// kEndMargin of the search only turns it into a very steep continuous step.
bool polesPositive(const SoilParams& s, const WedgeInput& in, double v) {
  if (!(in.depth > 0.0)) return true;
  const double t = std::tanh(-s.c1 * v), de = t * s.delta, ca = t * s.ca, d = in.depth;
  const double coef0 = 0.5 * s.gamma * d * d * std::sin(in.alpha + s.phi) + s.c * d * std::cos(s.phi);
  const double bm = kPi - (de + in.rho + s.phi);
  if (bm <= detail::kMinInterval) return coef0 >= 0.0;
  const double sap = std::sin(in.alpha + s.phi + bm);
  const double A_end = (0.5 * s.gamma * d * d * (1 / std::tan(in.rho) + 1 / std::tan(bm)) + in.Q) * sap +
                       s.c * d * std::cos(s.phi) / std::sin(bm) - ca * d * std::cos(in.rho + s.phi + bm) / std::sin(in.rho);
  return coef0 >= 0.0 && A_end > 0.0;
}

bool stableSlope(double alpha_deg, double rho_deg, double phi_deg, double delta_eff_deg) {
  return alpha_deg + phi_deg >= 0.0 && alpha_deg <= rho_deg + delta_eff_deg;
}

}  // namespace

TEST_CASE("the continuity detector finds a jump and accepts a cusp") {
  auto all = [](double) { return true; };
  const Jump step = findJump([](double x) { return x < 0.3 ? 1.0 : 1.001; }, all, 0.0, 1.0, 100);
  CHECK(step.found);
  CHECK(step.x == doctest::Approx(0.3).scale(0).epsilon(1e-6));
  CHECK_FALSE(findJump([](double x) { return std::sqrt(std::fabs(x - 0.3)); }, all, 0.0, 1.0, 100).found);
  CHECK_FALSE(findJump([](double x) { return 1.0 / (x + 1e-3); }, all, 0.0, 1.0, 100).found);
}

TEST_CASE("dense grid: finite, bounded, beta inside its interval") {
  long count = 0, singular = 0, clamped = 0, inactive = 0;
  for (int ir = 0; ir <= 30; ++ir) {
    const double rho_deg = 1.0 + 178.0 * ir / 30;
    for (double alpha_deg : {-45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0})
      for (double phi_deg : {0.0, 10.0, 20.0, 30.0, 40.0, 50.0})
        for (double dfrac : {0.0, 0.5, 1.0})
          for (double d : {0.0, 0.01, 0.5, 2.0, 5.0})
            for (const Combo& k : kCombos)
              for (double v : {-5.0, -0.01, 0.0, 0.004, 5.0}) {
                const SoilParams soil = soilOf(phi_deg, dfrac * phi_deg, k);
                const WedgeInput in = wedgeOf(alpha_deg, rho_deg, d, k.Q);
                const FeeResult r = solveFee(soil, in, v);
                ++count;
                const bool ok = finiteResult(r) && r.force_per_width >= 0.0 && r.normal_per_width >= 0.0 &&
                                toolForcePerWidth(r, in).allFinite();
                if (!ok) {
                  CAPTURE(rho_deg);
                  CAPTURE(alpha_deg);
                  CAPTURE(phi_deg);
                  CAPTURE(dfrac);
                  CAPTURE(d);
                  CAPTURE(v);
                  CAPTURE(k.c);
                  CAPTURE(k.ca);
                  CAPTURE(k.Q);
                  FAIL_CHECK("non-finite or negative output");
                  continue;
                }
                const double F_sing = soil.k_sing * d / soil.nominal_depth;
                if (!r.active) {
                  ++inactive;
                  if (r.force_per_width != 0.0 || d > 0.0) FAIL_CHECK("inactive slice with a force, d = " << d);
                  continue;
                }
                if (r.force_per_width > F_sing) FAIL_CHECK("F above the cap");
                if (std::fabs(r.tangential_per_width) > 2.0 * F_sing) FAIL_CHECK("tangential above 2 F_sing");
                const double beta_max = kPi - (r.delta_eff + std::max(in.rho, detail::kMinRho) + soil.phi);
                if (beta_max >= detail::kMinInterval) {
                  if (!(r.beta > 0.0 && r.beta < beta_max)) FAIL_CHECK("beta " << r.beta << " outside (0, " << beta_max << ")");
                } else if (!r.singular || r.force_per_width != F_sing) {
                  FAIL_CHECK("no interval but not singular");
                }
                singular += r.singular;
                clamped += r.clamped_negative;
              }
  }
  MESSAGE("grid: " << count << " solves, " << singular << " singular, " << clamped << " clamped, "
                   << inactive << " inactive");
}

TEST_CASE("continuity in rho, alpha, depth (across the cap) and v_bw (across 0)") {
  struct Base {
    double alpha, phi, delta, d, v;
    Combo k;
  };
  const std::vector<Base> bases = {
      {0, 35, 20, 0.5, -1, {0, 0, 0}},        {0, 35, 20, 0.5, -1, {10000, 3000, 2000}},
      {15, 30, 15, 1.0, -0.004, {0, 0, 500}}, {-20, 40, 25, 0.3, 0.0, {5000, 0, 0}},
      {30, 45, 30, 2.0, -5, {0, 2000, 0}},    {-10, 20, 20, 0.05, 0.002, {1000, 500, 100}},
      {0, 0, 0, 0.7, -1, {20000, 0, 0}},      {40, 50, 10, 4.0, 5, {0, 0, 0}}};
  int sweeps = 0;
  for (const Base& b : bases) {
    CAPTURE(b.alpha);
    CAPTURE(b.phi);
    CAPTURE(b.delta);
    CAPTURE(b.d);
    CAPTURE(b.v);
    CAPTURE(b.k.c);
    CAPTURE(b.k.ca);
    CAPTURE(b.k.Q);
    SoilParams soil = soilOf(b.phi, b.delta, b.k);
    auto in_at = [&](double alpha_deg, double rho_deg, double d) { return wedgeOf(alpha_deg, rho_deg, d, b.k.Q); };
    // rho from 1 to 179 deg through the singular onset.
    auto Frho = [&](double r) { return solveFee(soil, in_at(b.alpha, r, b.d), b.v).force_per_width; };
    auto Drho = [&](double r) { return polesPositive(soil, in_at(b.alpha, r, b.d), b.v); };
    Jump j = findJump(Frho, Drho, 1.0, 179.0, 1500);
    CHECK_MESSAGE(!j.found, "rho jump at " << j.x << " deg, " << j.size);
    // alpha for rho = 60.
    auto Falpha = [&](double a) { return solveFee(soil, in_at(a, 60.0, b.d), b.v).force_per_width; };
    auto Dalpha = [&](double a) { return polesPositive(soil, in_at(a, 60.0, b.d), b.v); };
    j = findJump(Falpha, Dalpha, -45.0, 45.0, 600);
    CHECK_MESSAGE(!j.found, "alpha jump at " << j.x << " deg, " << j.size);
    // depth through the cap: k_sing low enough that F_fee (~d^2) crosses F_sing (~d).
    SoilParams capped = soil;
    capped.k_sing = 2e4;
    auto Fd = [&](double d) { return solveFee(capped, in_at(b.alpha, 60.0, d), b.v).force_per_width; };
    auto Dd = [&](double d) { return polesPositive(capped, in_at(b.alpha, 60.0, d), b.v); };
    j = findJump(Fd, Dd, 1e-3, 5.0, 800);
    CHECK_MESSAGE(!j.found, "depth jump at " << j.x << " m, " << j.size);
    // v_bw through 0, where delta' and c_a' change sign.
    auto Fv = [&](double v) { return solveFee(soil, in_at(b.alpha, 60.0, b.d), v).force_per_width; };
    auto Tv = [&](double v) { return solveFee(soil, in_at(b.alpha, 60.0, b.d), v).tangential_per_width; };
    auto Dv = [&](double v) { return polesPositive(soil, in_at(b.alpha, 60.0, b.d), v); };
    j = findJump(Fv, Dv, -0.1, 0.1, 800);
    CHECK_MESSAGE(!j.found, "v_bw jump at " << j.x << " m/s, " << j.size);
    j = findJump(Tv, Dv, -0.1, 0.1, 800);
    CHECK_MESSAGE(!j.found, "tangential jump at " << j.x << " m/s, " << j.size);
    sweeps += 5;
  }
  MESSAGE(sweeps << " sweeps, no jump inside the continuity domain");
}

TEST_CASE("monotone in depth, gamma, c and Q for c_a = 0 on a stable slope") {
  long checks = 0;
  for (double rho_deg : {10.0, 30.0, 60.0, 90.0, 120.0, 150.0})
    for (double alpha_deg : {-30.0, 0.0, 30.0})
      for (double phi_deg : {10.0, 30.0, 45.0})
        for (double v : {-1.0, 0.0, 1.0})
          for (const Combo& k : {Combo{0, 0, 0}, Combo{8000, 0, 1000}}) {
            const double delta_deg = 0.6 * phi_deg, delta_eff = -std::tanh(100.0 * v) * delta_deg;
            if (!stableSlope(alpha_deg, rho_deg, phi_deg, delta_eff)) continue;
            const SoilParams base = soilOf(phi_deg, delta_deg, k);
            auto F = [&](SoilParams s, double d, double Q) {
              return solveFee(s, wedgeOf(alpha_deg, rho_deg, d, Q), v).force_per_width;
            };
            CAPTURE(rho_deg);
            CAPTURE(alpha_deg);
            CAPTURE(phi_deg);
            CAPTURE(v);
            double prev = 0.0;
            for (int i = 1; i <= 60; ++i) {  // depth
              const double f = F(base, 5.0 * i / 60, k.Q);
              CHECK(f >= prev * (1 - 1e-12));
              prev = f;
              ++checks;
            }
            prev = -1.0;
            for (int i = 0; i <= 20; ++i) {  // gamma
              SoilParams s = base;
              s.gamma = 25000.0 * i / 20;
              const double f = F(s, 0.7, k.Q);
              CHECK(f >= prev * (1 - 1e-12));
              prev = f;
              ++checks;
            }
            prev = -1.0;
            for (int i = 0; i <= 20; ++i) {  // c
              SoilParams s = base;
              s.c = 40000.0 * i / 20;
              const double f = F(s, 0.7, k.Q);
              CHECK(f >= prev * (1 - 1e-12));
              prev = f;
              ++checks;
            }
            prev = -1.0;
            for (int i = 0; i <= 20; ++i) {  // Q
              const double f = F(base, 0.7, 20000.0 * i / 20);
              CHECK(f >= prev * (1 - 1e-12));
              prev = f;
              ++checks;
            }
          }
  MESSAGE(checks << " monotonicity steps");
}

TEST_CASE("tangential force changes sign with v_bw . i_b") {
  // tangential = F sin(delta') + c_a' d / sin(rho), with delta', c_a' ~ tanh(-c1 v): positive
  // (up the blade) while the wedge slides up it (v < 0), zero at v = 0, negative pulled out.
  for (double rho_deg : {30.0, 60.0, 90.0, 120.0})
    for (double ca : {0.0, 3000.0}) {
      SoilParams soil = soilOf(35, 20, Combo{2000, ca, 0});
      const WedgeInput in = wedgeOf(0, rho_deg, 0.5, 300);
      CAPTURE(rho_deg);
      CAPTURE(ca);
      for (double v : {-5.0, -0.1, -1e-3, -1e-6}) {
        CHECK(solveFee(soil, in, v).tangential_per_width > 0.0);
        CHECK(solveFee(soil, in, -v).tangential_per_width < 0.0);
      }
      CHECK(solveFee(soil, in, 0.0).tangential_per_width == 0.0);
      // Smooth through zero: slope at 0 from central differences agrees at two step sizes.
      auto T = [&](double v) { return solveFee(soil, in, v).tangential_per_width; };
      const double s1 = (T(1e-5) - T(-1e-5)) / 2e-5, s2 = (T(2e-5) - T(-2e-5)) / 4e-5;
      CHECK(s1 < 0.0);
      CHECK(std::fabs(s1 - s2) < 1e-3 * std::fabs(s1));
    }
}

TEST_CASE("outside the continuity domain: the model's own jump is clamped, not NaN") {
  // Unstable slope (alpha < -phi) without cohesion: the weight drives the wedge, F -> -inf
  // at beta -> 0, so F = 0 and clamped_negative. With cohesion the wedge holds at small depth
  // (the c term's 1/beta pole dominates) and lets go where gamma d |sin(alpha+phi)| / 2 > c cos(phi).
  SoilParams soil = soilOf(20, 10, Combo{0, 0, 0});
  const FeeResult r = solveFee(soil, wedgeOf(-30, 60, 0.5, 0), -1.0);
  CHECK(r.clamped_negative);
  CHECK(r.force_per_width == 0.0);
  soil.c = 1000.0;
  const double d_crit = 2 * 1000.0 * std::cos(20 * kDeg) / (soil.gamma * std::sin(10 * kDeg));
  const FeeResult hold = solveFee(soil, wedgeOf(-30, 60, 0.9 * d_crit, 0), -1.0);
  const FeeResult go = solveFee(soil, wedgeOf(-30, 60, 1.1 * d_crit, 0), -1.0);
  CHECK(hold.force_per_width > 0.0);
  CHECK_FALSE(hold.clamped_negative);
  CHECK(go.force_per_width == 0.0);
  CHECK(go.clamped_negative);
  // Blade pulled out (c_a' < 0) with adhesion stronger than the wedge at beta_max: the
  // numerator there turns negative between v = 0.005 and 0.02 m/s and F drops to the clamp.
  SoilParams sticky = soilOf(45, 30, Combo{0, 2000, 0});
  const WedgeInput in = wedgeOf(30, 60, 2.0, 0);
  CHECK(polesPositive(sticky, in, 0.005));
  CHECK_FALSE(polesPositive(sticky, in, 0.02));
  CHECK(solveFee(sticky, in, 0.005).force_per_width > 0.0);
  const FeeResult pulled = solveFee(sticky, in, 0.02);
  CHECK(pulled.force_per_width == 0.0);
  CHECK(pulled.clamped_negative);
}

TEST_CASE("velocity modes through the pole delta + rho + phi = pi: continuous, rising into the cap, never falling") {
  // Flat cohesionless ground, the slice pushed horizontally. Under the static decomposition the
  // static wedge's beta -> 0 at the pole (rho = 125 deg here), b -> 0 and delta' -> 0 moved the
  // pole away: the normal force per width fell from 228 to 146 kN/m between rho 122 and 124 deg
  // and to 11 kN/m at 125 deg. fee.cpp blends Static into the fixed point as the static wedge
  // approaches the cap (docs/wedge_physics.md "Static decomposition at the pole"); Previous
  // without a history is Static.
  const SoilParams soil;
  for (VelocityBeta mode : {VelocityBeta::Static, VelocityBeta::Previous, VelocityBeta::FixedPoint}) {
    for (double speed : {1.0, 0.1}) {
      for (double d : {0.1, 0.25, 1.0}) {
        CAPTURE(velocityBetaName(mode));
        CAPTURE(speed);
        CAPTURE(d);
        auto solve = [&](double rho_deg) {
          return solveFeeWithVelocity(soil, wedgeOf(0.0, rho_deg, d, 0.0), Vec2(speed, 0.0), -1.0, mode);
        };
        auto normal = [&](double rho_deg) { return solve(rho_deg).normal_per_width; };
        const Jump j = findJump(normal, [](double) { return true; }, 100.0, 150.0, 500);
        CHECK_MESSAGE(!j.found, "rho jump at " << j.x << " deg, " << j.size);
        const double cap = soil.k_sing * d / soil.nominal_depth;
        double previous = 0.0, worst_fall = 0.0;
        for (int i = 0; i <= 500; ++i) {
          const double rho = 100.0 + 0.1 * i;
          const FeeResult r = solve(rho);
          REQUIRE(finiteResult(r));
          CHECK(r.force_per_width <= cap * (1.0 + 1e-12));
          worst_fall = std::max(worst_fall, (previous - r.normal_per_width) / cap);
          previous = r.normal_per_width;
          // Where the static wedge is singular the static modes are the fixed point.
          if (mode != VelocityBeta::FixedPoint && solveFee(soil, wedgeOf(0.0, rho, d, 0.0), -1e9).singular) {
            const FeeResult fp = solveFeeWithVelocity(soil, wedgeOf(0.0, rho, d, 0.0), Vec2(speed, 0.0), -1.0,
                                                      VelocityBeta::FixedPoint);
            CHECK(r.normal_per_width == fp.normal_per_width);
          }
        }
        // Past the pole every mode ends at the cap with delta' -> 0 (no interval for delta' = 0 either).
        CHECK(solve(146.0).normal_per_width == doctest::Approx(cap).scale(0).epsilon(1e-12));
        // Never falls by more than 0.1% of the cap between 0.1 deg neighbours (the blend band
        // may dip by less: measured 0.09% at 0.1 m/s, d = 0.1 m).
        CHECK(worst_fall < 1e-3);
      }
    }
  }
}
