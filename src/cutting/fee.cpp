// The Fundamental Equation of Earthmoving (Reece 1964) with McKyes' (1985) trial wedges as
// the paper writes it (section "Terrain Reactions on the Tool", Eq. 1-2a/2b) and its
// velocity effect (section "Velocity Effect", Eq. 3). docs/model.md sections 3-5.
//
// Numerics, and why:
// - F(beta) = A(beta) / sin(delta'+rho+phi+beta) has poles at both ends of the open interval
//   (0, beta_max), beta_max = pi - (delta'+rho+phi). The denominator is evaluated as
//   sin(beta_max - beta), which stays > 0 on the interval even where the sum form would be
//   lost in round-off. The search runs over [eta, 1-eta] min(beta_max, pi - rho) (eta = 1e-9):
//   beyond pi - rho the wedge would have negative area (betaUpperBound).
// - The trial wedge is found by sampling F at 48 points, then solving dF/dbeta = 0 in the best
//   bracket with Brent's root finder on the analytic slope A'D - AD' (beta to ~1e-14 rad,
//   which the fixed point below needs: a minimiser on values alone is limited to
//   sqrt(machine eps) ~ 1e-8 in beta). Golden section is the fallback where the slope does
//   not change sign in the bracket; boundary minima (e.g. surcharge only) return the end.
// - Singular configurations (delta'+rho+phi >= pi - 1e-9, i.e. no interval, or F above the
//   cap) give F_sing = k_sing d / nominal_depth; F = min(F_fee, F_sing) keeps the force
//   continuous into the singularity. beta and the N-factors are reported as 0 when there is
//   no interval (no wedge exists). A negative F_fee (adhesion or an unstable slope driving
//   the wedge) is clamped to 0 and flagged.
// - The adhesion term of the tangential force, c_a' d / sin rho, is capped in magnitude at
//   F_sing as well: for rho -> 0 the submerged length d / sin rho is unbounded.
#include "cutting/fee.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "cutting/fee_detail.h"

namespace terracut {

namespace {

constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const char* what, double value) {
  if (ok) return;
  std::ostringstream os;
  os << "fee: " << what << " (got " << value << ")";
  throw Error(os.str());
}

void validate(const SoilParams& s, const WedgeInput& in) {
  require(std::isfinite(s.gamma) && s.gamma >= 0.0, "gamma must be finite and >= 0 [N/m^3]", s.gamma);
  require(std::isfinite(s.phi) && s.phi >= 0.0 && s.phi < 0.5 * kPi, "phi must be in [0, pi/2) [rad]", s.phi);
  require(std::isfinite(s.c) && s.c >= 0.0, "c must be finite and >= 0 [Pa]", s.c);
  require(std::isfinite(s.delta) && s.delta >= 0.0 && s.delta < 0.5 * kPi,
          "delta must be in [0, pi/2) [rad]", s.delta);
  require(std::isfinite(s.ca) && s.ca >= 0.0, "ca must be finite and >= 0 [Pa]", s.ca);
  require(std::isfinite(s.c1) && s.c1 >= 0.0, "c1 must be finite and >= 0 [s/m]", s.c1);
  require(std::isfinite(s.k_sing) && s.k_sing >= 0.0, "k_sing must be finite and >= 0 [N/m]", s.k_sing);
  require(std::isfinite(s.nominal_depth) && s.nominal_depth > 0.0,
          "nominal_depth must be finite and > 0 [m]", s.nominal_depth);
  require(std::isfinite(in.alpha), "alpha must be finite [rad]", in.alpha);
  require(std::isfinite(in.depth), "depth must be finite [m]", in.depth);
  require(std::isfinite(in.Q), "Q must be finite [N/m]", in.Q);
  require(std::isfinite(in.rho), "rho must be finite [rad]", in.rho);
  require(std::isfinite(in.q_pressure), "q_pressure must be finite [Pa]", in.q_pressure);
  if (in.profile) {
    require(std::isfinite(in.profile->bin) && in.profile->bin > 0.0,
            "surcharge profile bin must be finite and > 0 [m]", in.profile->bin);
    for (double c : in.profile->cumulative)
      require(std::isfinite(c), "surcharge profile load must be finite [N/m]", c);
  }
  // The tool line crosses L inside the soil only for rho in (0, pi); a caller with a depth
  // but no crossing has a geometry bug, not a singular wedge.
  if (in.depth > 0.0) require(in.rho > 0.0 && in.rho < kPi, "rho must be in (0, pi) [rad]", in.rho);
}

/// One wedge with a given Eq. 3 factor s = tanh(-c1 b) in [-1, 1] (s = 1 is the paper's
/// static assumption: the wedge slides up the blade).
FeeResult solveWithFactor(const SoilParams& soil, const WedgeInput& in, double s, double b) {
  FeeResult r;
  r.v_bw = b;
  // Eq. 3, the friction bounded by the soil's own (docs/model.md section 5, "Blade friction
  // bounded by the soil's"): where the blade would transmit more friction than the soil next
  // to it, that soil shears instead, so |delta'| <= phi. Without the bound F jumped at
  // delta' = -phi, to a sliver wedge of no force below it.
  r.delta_eff = std::clamp(s * soil.delta, -soil.phi, soil.phi);
  r.ca_eff = s * soil.ca;  // Eq. 3
  if (!(in.depth > 0.0)) return r;
  r.active = true;

  const double d = in.depth;
  const double rho = std::max(in.rho, detail::kMinRho);
  const double F_sing = soil.k_sing * d / soil.nominal_depth;
  const double beta_max = kPi - (r.delta_eff + rho + soil.phi);

  double F = F_sing;
  if (beta_max < detail::kMinInterval) {
    r.singular = true;  // no trial wedge can be in equilibrium (paper, Figure 1-b-bottom)
  } else {
    const detail::Wedge w = detail::makeWedge(soil, in, rho, r.delta_eff, r.ca_eff);
    const double beta = detail::minimizeWedge(w);
    r.beta = beta;
    // Eq. 2a/2b at beta with the denominator in its round-off-safe form.
    const double D = std::sin(beta_max - beta);
    const double s_apb = std::sin(in.alpha + soil.phi + beta);
    const double sin_rho = std::sin(rho);
    r.N_gamma = (std::cos(rho) / sin_rho + std::cos(beta) / std::sin(beta)) * s_apb / (2.0 * D);
    r.N_Q = s_apb / D;
    r.N_c = std::cos(soil.phi) / (std::sin(beta) * D);
    r.N_a = -std::cos(rho + soil.phi + beta) / (sin_rho * D);
    r.Q = detail::wedgeSurcharge(w, beta, nullptr);
    r.wedge_length = d * (w.cot_rho + std::cos(beta) / std::sin(beta));
    const double F_weight = soil.gamma * d * d * r.N_gamma;
    double F_fee = F_weight + soil.c * d * r.N_c + r.Q * r.N_Q + r.ca_eff * d * r.N_a;  // Eq. 1
    if (std::isnan(F_fee)) F_fee = std::numeric_limits<double>::infinity();  // inf - inf: a pole
    if (F_fee < 0.0) {
      F_fee = 0.0;
      r.clamped_negative = true;
    }
    if (F_fee > F_sing) {
      r.singular = true;
    } else {
      F = F_fee;
      // Weight term: triangular pressure, resultant at 1/3 from the tip; the other terms are
      // uniform along the blade (1/2). All terms share cos(delta'), so their normal parts are
      // in the ratio of their F parts (docs/wedge_physics.md).
      if (F_fee > 0.0) {
        r.weight_share = std::clamp(F_weight / F_fee, 0.0, 1.0);
        r.lever_fraction = std::clamp((F_weight / 3.0 + 0.5 * (F_fee - F_weight)) / F_fee, 0.0, 1.0);
      }
    }
  }
  r.force_per_width = F;
  r.normal_per_width = F * std::cos(r.delta_eff);
  const double adhesion = std::clamp(r.ca_eff * d / std::sin(rho), -F_sing, F_sing);
  r.tangential_per_width = F * std::sin(r.delta_eff) + adhesion;
  return r;
}

}  // namespace

namespace detail {

NFactors paperNFactors(double alpha, double rho, double phi, double delta, double beta) {
  NFactors n;
  const double den = std::sin(delta + rho + phi + beta);
  n.N_gamma = (1.0 / std::tan(rho) + 1.0 / std::tan(beta)) * std::sin(alpha + phi + beta) / (2.0 * den);
  n.N_Q = std::sin(alpha + phi + beta) / den;
  n.N_c = std::cos(phi) / (std::sin(beta) * den);
  n.N_a = -std::cos(rho + phi + beta) / (std::sin(rho) * den);
  return n;
}

Wedge makeWedge(const SoilParams& soil, const WedgeInput& in, double rho, double delta_eff,
                double ca_eff) {
  Wedge w;
  const double d = in.depth;
  w.beta_max = kPi - (delta_eff + rho + soil.phi);
  w.g2 = 0.5 * soil.gamma * d * d;
  w.cdcos = soil.c * d * std::cos(soil.phi);
  w.Q = in.Q;
  w.d = d;
  w.q_pressure = in.q_pressure;
  w.profile = in.profile;
  w.ka = ca_eff * d / std::sin(rho);
  w.cot_rho = std::cos(rho) / std::sin(rho);
  w.s_ap = std::sin(in.alpha + soil.phi);
  w.c_ap = std::cos(in.alpha + soil.phi);
  w.s_rp = std::sin(rho + soil.phi);
  w.c_rp = std::cos(rho + soil.phi);
  return w;
}

double wedgeSurcharge(const Wedge& w, double beta, double* dQ) {
  if (dQ) *dQ = 0.0;
  if (w.q_pressure == 0.0 && !w.profile) return w.Q;
  return wedgeSurchargeAt(w, std::sin(beta), std::cos(beta), dQ);
}

double wedgeSurchargeAt(const Wedge& w, double sb, double cb, double* dQ) {
  if (dQ) *dQ = 0.0;
  if (w.q_pressure == 0.0 && !w.profile) return w.Q;
  const double l = w.d * (w.cot_rho + cb / sb);  // wedge length along L [m]
  double Q = w.Q + w.q_pressure * l, rate = w.q_pressure;
  if (w.profile) {
    Q += w.profile->load(l);
    rate += w.profile->rate(l);
  }
  if (dQ) *dQ = rate * (-w.d / (sb * sb));  // dl/dbeta = -d / sin^2 beta
  return Q;
}

double wedgeForce(const Wedge& w, double beta) {
  return wedgeForceAt(w, std::sin(beta), std::cos(beta), std::sin(w.beta_max - beta));
}

double wedgeForceAt(const Wedge& w, double sb, double cb, double D) {
  const double s_apb = w.s_ap * cb + w.c_ap * sb;  // sin(alpha + phi + beta)
  const double c_rpb = w.c_rp * cb - w.s_rp * sb;  // cos(rho + phi + beta)
  const double Qb = wedgeSurchargeAt(w, sb, cb, nullptr);
  const double A = (w.g2 * (w.cot_rho + cb / sb) + Qb) * s_apb + w.cdcos / sb - w.ka * c_rpb;
  return A / D;
}

void sampleWedgeForces(const Wedge& w, double lo, double step, double hi, int K, double* f) {
  // Angle addition instead of three trig calls per sample: (sin, cos) of beta_k and of
  // beta_max - beta_k turn by +-step each sample, re-anchored exactly every 16 samples (the
  // recurrence's drift stays within a few ulp there; the refinement after the sampling
  // evaluates F and its slope directly).
  const double cs = std::cos(step), ss = std::sin(step);
  double sb = 0.0, cb = 1.0, sx = 0.0, cx = 1.0;
  for (int k = 0; k < K - 1; ++k) {
    if (k % 16 == 0) {
      const double beta = lo + step * k;
      sb = std::sin(beta);
      cb = std::cos(beta);
      sx = std::sin(w.beta_max - beta);
      cx = std::cos(w.beta_max - beta);
    } else {
      const double sb1 = sb * cs + cb * ss, cb1 = cb * cs - sb * ss;
      const double sx1 = sx * cs - cx * ss, cx1 = cx * cs + sx * ss;
      sb = sb1;
      cb = cb1;
      sx = sx1;
      cx = cx1;
    }
    f[k] = wedgeForceAt(w, sb, cb, sx);
  }
  if (K > 0) f[K - 1] = wedgeForce(w, hi);
}

double wedgeSlope(const Wedge& w, double beta) {
  const double sb = std::sin(beta), cb = std::cos(beta);
  const double x = w.beta_max - beta;
  const double sx = std::sin(x), cx = std::cos(x);
  const double s_apb = w.s_ap * cb + w.c_ap * sb, c_apb = w.c_ap * cb - w.s_ap * sb;
  const double c_rpb = w.c_rp * cb - w.s_rp * sb, s_rpb = w.s_rp * cb + w.c_rp * sb;
  const double cot_sum = w.cot_rho + cb / sb;
  double dQ = 0.0;
  const double Qb = wedgeSurcharge(w, beta, &dQ);
  const double A = (w.g2 * cot_sum + Qb) * s_apb + w.cdcos / sb - w.ka * c_rpb;
  const double dA = w.g2 * (cot_sum * c_apb - s_apb / (sb * sb)) + Qb * c_apb + dQ * s_apb -
                    w.cdcos * cb / (sb * sb) + w.ka * s_rpb;
  // D = sin(x), dD/dbeta = -cos(x): A'D - AD' = A' sx + A cx.
  return dA * sx + A * cx;
}

namespace {

/// Minimum of F on [a, b] by Brent's method (Brent 1973, "localmin"; as in Numerical Recipes'
/// brent): parabolic steps through the three best points, golden-section steps where a
/// parabola is not trusted, so it also handles the kinks of a load profile. Tolerance
/// 1e-10 |x| + 1e-12 rad: F is flat at its minimum, so beta is only defined to about
/// sqrt(eps) ~ 1e-8 relative by F's values; below that the steps are golden and terminate.
/// Deterministic. About 15-25 evaluations of F against 58 for golden section to 1e-13.
double brentMinimum(const Wedge& w, double a, double b) {
  constexpr double kCGold = 0.3819660112501051;  // (3 - sqrt 5) / 2
  double x = a + kCGold * (b - a), v = x, u = x;
  double fx = wedgeForce(w, x), fv = fx, fw = fx;
  double wp = x;  // the second-best point ("w" in Brent's notation)
  double d = 0.0, e = 0.0;
  for (int it = 0; it < 100; ++it) {
    const double xm = 0.5 * (a + b);
    const double tol1 = 1e-10 * std::fabs(x) + 1e-12, tol2 = 2.0 * tol1;
    if (std::fabs(x - xm) <= tol2 - 0.5 * (b - a)) break;
    bool golden = true;
    if (std::fabs(e) > tol1) {
      const double r = (x - wp) * (fx - fv);
      double q = (x - v) * (fx - fw);
      double p = (x - v) * q - (x - wp) * r;
      q = 2.0 * (q - r);
      if (q > 0.0) p = -p;
      q = std::fabs(q);
      const double e_prev = e;
      e = d;
      if (!(std::fabs(p) >= std::fabs(0.5 * q * e_prev) || p <= q * (a - x) || p >= q * (b - x))) {
        d = p / q;  // parabolic step
        u = x + d;
        if (u - a < tol2 || b - u < tol2) d = std::copysign(tol1, xm - x);
        golden = false;
      }
    }
    if (golden) {
      e = (x >= xm) ? a - x : b - x;
      d = kCGold * e;
    }
    u = std::fabs(d) >= tol1 ? x + d : x + std::copysign(tol1, d);
    const double fu = wedgeForce(w, u);
    if (fu <= fx) {
      if (u >= x) a = x; else b = x;
      v = wp; fv = fw;
      wp = x; fw = fx;
      x = u; fx = fu;
    } else {
      if (u < x) a = u; else b = u;
      if (fu <= fw || wp == x) {
        v = wp; fv = fw;
        wp = u; fw = fu;
      } else if (fu <= fv || v == x || v == wp) {
        v = u; fv = fu;
      }
    }
  }
  return x;
}

/// Minimum of F in [a, m] (side < 0) or [m, b] (side > 0) given the slope signs.
double refineSide(const Wedge& w, double lo, double hi, double glo, double ghi) {
  if (glo < 0.0 && ghi > 0.0) {
    auto g = [&w](double x) { return wedgeSlope(w, x); };
    return brentZero(g, lo, hi, glo, ghi, 1e-15, 100);
  }
  return brentMinimum(w, lo, hi);
}

/// A load profile makes F(beta) piecewise smooth (kinks at the bin edges) and possibly
/// multi-modal (a pile at some distance is a step in Q(beta)): every local minimum of the
/// samples is refined by Brent's minimiser over its two neighbouring intervals and the best
/// refined value wins (never worse than the best sample).
template <size_t K, class At>
double minimizeProfiled(const Wedge& w, const std::array<double, K>& f, At&& at) {
  double best_x = at(0), best_f = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < K; ++k) {
    const double fk = f[k];
    if (!(fk <= (k > 0 ? f[k - 1] : fk)) || !(fk <= (k < K - 1 ? f[k + 1] : fk))) continue;
    const int ki = int(k);
    const double x = brentMinimum(w, at(std::max(ki - 1, 0)), at(std::min(ki + 1, int(K) - 1)));
    const double fx = wedgeForce(w, x);
    const double xb = fx <= fk ? x : at(ki), fb = std::min(fx, fk);
    if (fb < best_f) {
      best_f = fb;
      best_x = xb;
    }
  }
  return best_x;
}

}  // namespace

double minimizeWedge(const Wedge& w) {
  constexpr int K = kBetaSamples;
  // The search interval: Eq. 2's poles and the wedge's positive area (betaUpperBound; rho
  // recovered from cot rho, atan2 gives it in (0, pi)).
  const double top = betaUpperBound(std::atan2(1.0, w.cot_rho), w.beta_max);
  const double lo = top * kEndMargin, hi = top * (1.0 - kEndMargin);
  const double step = (hi - lo) / (K - 1);
  std::array<double, size_t(K)> f;
  sampleWedgeForces(w, lo, step, hi, K, f.data());
  int best = -1;
  double f_best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < K; ++k) {
    if (f[size_t(k)] < f_best) {  // NaN never wins; ties keep the first (deterministic)
      f_best = f[size_t(k)];
      best = k;
    }
  }
  if (best < 0) return 0.5 * (lo + hi);  // every sample NaN: cannot happen for finite input
  auto at = [&](int k) { return k == K - 1 ? hi : lo + step * k; };
  if (w.profile) return minimizeProfiled(w, f, at);
  const double m = at(best);
  const double gm = wedgeSlope(w, m);
  double cand = m;
  if (gm > 0.0 && best > 0) {
    const double a = at(best - 1);
    cand = refineSide(w, a, m, wedgeSlope(w, a), gm);
  } else if (gm < 0.0 && best < K - 1) {
    const double b = at(best + 1);
    cand = refineSide(w, m, b, gm, wedgeSlope(w, b));
  }
  // A root of the slope that is not below the best sample (a maximum found in a bracket
  // holding a max and a min) is rejected: the result is never worse than the sampling.
  return wedgeForce(w, cand) <= f_best ? cand : m;
}

}  // namespace detail

double betaUpperBound(double rho, double beta_max_fee) {
  return std::min(beta_max_fee, kPi - rho);
}

// ---- slice geometry (docs/model.md section 3) -----------------------------------------------------------------

Vec2 toolLineUp(double alpha, double rho) {
  const double a = alpha - rho + kPi;
  return Vec2(std::cos(a), std::sin(a));
}

Vec2 toolFrontNormal(double alpha, double rho) {
  const double a = alpha - rho + 0.5 * kPi;
  return Vec2(std::cos(a), std::sin(a));
}

Vec2 failurePlaneUp(double alpha, double beta) {
  const double a = alpha + beta;
  return Vec2(std::cos(a), std::sin(a));
}

double bladeWedgeSpeed(const Vec2& v_b, double alpha, double rho, double beta) {
  const Vec2 ib = toolLineUp(alpha, rho), iw = failurePlaneUp(alpha, beta);
  // v = a i_w + b i_b; crossing with i_w removes a: v x i_w = b (i_b x i_w).
  const double det = ib.x() * iw.y() - ib.y() * iw.x();
  if (std::fabs(det) < detail::kDegenerateBasis) return v_b.dot(ib);
  return (v_b.x() * iw.y() - v_b.y() * iw.x()) / det;
}

double wedgeSpeed(const Vec2& v_b, double alpha, double rho, double beta) {
  const Vec2 ib = toolLineUp(alpha, rho), iw = failurePlaneUp(alpha, beta);
  // v = a i_w + b i_b; crossing with i_b removes b: v x i_b = a (i_w x i_b).
  const double det = iw.x() * ib.y() - iw.y() * ib.x();
  if (std::fabs(det) < detail::kDegenerateBasis) return v_b.dot(iw);
  return (v_b.x() * ib.y() - v_b.y() * ib.x()) / det;
}

double incipientSpeed(double c1) {
  return c1 > 0.0 ? detail::kIncipientArgument / c1 : std::numeric_limits<double>::infinity();
}

Vec2 incipientVelocity(const Vec2& v_b, double c1) {
  const double speed = v_b.norm();
  if (!(c1 > 0.0) || !(speed > 0.0)) return v_b;
  const double floor = incipientSpeed(c1);
  return speed >= floor ? v_b : Vec2(v_b * (floor / speed));
}

FeeResult gateOnApproach(const FeeResult& r, double c1) {
  FeeResult g = r;
  if (!r.active) return g;
  g.passive_gate = std::max(0.0, std::tanh(c1 * r.v_w));
  const double adhesion = r.tangential_per_width - r.force_per_width * std::sin(r.delta_eff);
  g.force_per_width = g.passive_gate * r.force_per_width;
  g.normal_per_width = g.passive_gate * r.normal_per_width;
  g.tangential_per_width = g.force_per_width * std::sin(r.delta_eff) + adhesion;
  return g;
}

double SurchargeProfile::load(double l) const {
  const int n = int(cumulative.size());
  if (n == 0 || !(l > 0.0)) return 0.0;
  const double x = l / bin;
  if (x >= double(n - 1)) return cumulative.back();
  const int k = int(x);
  return cumulative[size_t(k)] + (x - k) * (cumulative[size_t(k) + 1] - cumulative[size_t(k)]);
}

double SurchargeProfile::rate(double l) const {
  const int n = int(cumulative.size());
  if (n < 2 || !(l > 0.0)) return 0.0;
  const double x = l / bin;
  if (x >= double(n - 1)) return 0.0;
  const int k = int(x);
  return (cumulative[size_t(k) + 1] - cumulative[size_t(k)]) / bin;
}

const char* velocityBetaName(VelocityBeta mode) {
  switch (mode) {
    case VelocityBeta::Static: return "static";
    case VelocityBeta::Previous: return "previous";
    case VelocityBeta::FixedPoint: return "fixed_point";
  }
  return "static";
}

VelocityBeta parseVelocityBeta(const std::string& text, const std::string& key) {
  for (VelocityBeta m : {VelocityBeta::Static, VelocityBeta::Previous, VelocityBeta::FixedPoint})
    if (text == velocityBetaName(m)) return m;
  throw Error(key + ": '" + text + "' is not one of static, previous, fixed_point");
}

Vec2 toolForcePerWidth(const FeeResult& r, const WedgeInput& in) {
  if (!r.active) return Vec2::Zero();
  return -r.normal_per_width * toolFrontNormal(in.alpha, in.rho) +
         r.tangential_per_width * toolLineUp(in.alpha, in.rho);
}

double submergedToolLength(const WedgeInput& in) {
  if (!(in.depth > 0.0)) return 0.0;
  return in.depth / std::sin(std::max(in.rho, detail::kMinRho));
}

// ---- Eq. 1-3 -----------------------------------------------------------------------------------

FeeResult solveFee(const SoilParams& soil, const WedgeInput& in, double v_bw_dot_ib) {
  validate(soil, in);
  require(std::isfinite(v_bw_dot_ib), "v_bw . i_b must be finite [m/s]", v_bw_dot_ib);
  return solveWithFactor(soil, in, std::tanh(-soil.c1 * v_bw_dot_ib), v_bw_dot_ib);
}

FeeResult solveStaticFee(const SoilParams& soil, const WedgeInput& in) {
  validate(soil, in);
  return solveWithFactor(soil, in, 1.0, 0.0);
}

// The velocity effect needs b = v_bw . i_b, which depends on i_w(beta), while beta depends on
// delta'(b). We look for the fixed point beta* = B(b(beta*)), B = the trial-wedge argmin:
// 1. plain iteration beta <- B(b(beta)) from beta_guess (or from the static solution,
//    delta' = delta, when beta_guess <= 0), stopping at |delta beta| < 1e-9 rad. Where tanh
//    saturates (|c1 b| > ~3) delta' hardly depends on beta and this converges in 2-3 solves.
// 2. near b = 0 the map's gain is ~ c1 |v| delta and the iteration can oscillate (it is
//    abandoned as soon as |g| shrinks by less than half with iterates of both signs); then the
//    root of g(beta) = B(b(beta)) - beta is found by Brent's method, bracketed by iterates of
//    opposite g or else by [0, pi - (rho + phi - delta)] (g(0) >= 0 and g < 0 at the upper end,
//    since B < its interval end; B = 0 for a singular wedge keeps g continuous).
// If g has a jump instead of a root (B can jump where F has two equal minima), the result is
// the solve at the final bracket point and velocity_converged = false: deterministic.
//
// VelocityBeta::Static and ::Previous decompose once, with the static wedge's beta
// (delta' = delta) or the slice's previous beta, and solve the wedge with the resulting
// delta': one or two wedge solves, no iteration (docs/wedge_physics.md says why Static is
// the default).
//
// Static at the pole (docs/wedge_physics.md "Static decomposition at the pole"): as
// delta + rho + phi -> pi the static wedge's beta -> 0, its failure plane turns along L, the
// decomposition gives b -> 0 and delta' -> 0, which moves the pole away: the force fell from
// the cap to the regular FEE (228 -> 146 kN/m per width between rho 122 and 124 deg at
// d = 0.25 m, 11 kN/m at 125 deg where the static wedge has no interval and beta = 0). The
// static wedge's beta is no failure direction once that wedge is singular. So the Static
// result is blended into the fixed point's (whose wedge is consistent with its own delta')
// with the weight w = smoothstep((x - x0) / (1 - x0)), x = F_static / F_sing the static
// wedge's force relative to the cap (1 when it is singular), x0 = kStaticBlendStart: w = 0
// (pure Static) for F_static <= x0 F_sing, w = 1 (the fixed point) where the static wedge is
// singular, continuous between.
namespace {

struct VelocitySolver {
  const SoilParams& soil;
  const WedgeInput& in;
  const Vec2& v_b;
  int solves = 0;
  /// The static wedge (factor 1, Eq. 3 with delta' = delta) once solved: where tanh
  /// saturates to exactly 1 (|c1 b| > ~19, b < 0) a solve is that same wedge, since b enters
  /// solveWithFactor only through the factor and as FeeResult::v_bw.
  const FeeResult* static_wedge = nullptr;

  FeeResult at(double beta) {
    ++solves;
    const double b = bladeWedgeSpeed(v_b, in.alpha, in.rho, beta);
    const double factor = std::tanh(-soil.c1 * b);
    FeeResult r;
    if (static_wedge && factor == 1.0) {
      r = *static_wedge;
      r.v_bw = b;
    } else {
      r = solveWithFactor(soil, in, factor, b);
    }
    r.v_w = wedgeSpeed(v_b, in.alpha, in.rho, beta);
    r.beta_velocity = beta;
    return r;
  }

  FeeResult fixedPoint(double beta) {
    double b_pos = 0.0, g_pos = std::numeric_limits<double>::quiet_NaN();  // an iterate with g > 0
    double b_neg = 0.0, g_neg = std::numeric_limits<double>::quiet_NaN();  // an iterate with g < 0
    FeeResult r;
    double g_prev = std::numeric_limits<double>::infinity();
    for (int it = 0; it < detail::kFixedPointMaxIter; ++it) {
      r = at(beta);
      const double g = r.beta - beta;
      if (std::fabs(g) < detail::kFixedPointTol) return r;
      if (g > 0.0) {
        b_pos = beta;
        g_pos = g;
      } else {
        b_neg = beta;
        g_neg = g;
      }
      // Not contracting (gain of the map > 1/2) and already bracketed: go to the root finder.
      if (std::fabs(g) > 0.5 * std::fabs(g_prev) && !std::isnan(g_pos) && !std::isnan(g_neg)) break;
      g_prev = g;
      beta = r.beta;
    }
    auto g = [&](double x) { return at(x).beta - x; };
    if (std::isnan(g_pos)) {
      b_pos = 0.0;
      g_pos = g(0.0);
    }
    if (std::isnan(g_neg)) {
      b_neg = std::max(kPi - (std::max(in.rho, detail::kMinRho) + soil.phi - soil.delta), 0.0);
      g_neg = g(b_neg);
    }
    double root = b_pos;
    if (g_pos * g_neg <= 0.0) root = detail::brentZero(g, b_pos, b_neg, g_pos, g_neg, 1e-15, 200);
    r = at(root);
    r.velocity_converged = std::fabs(r.beta - root) < detail::kFixedPointTol;
    return r;
  }
};

/// (1 - w) a + w b for every continuous field; flags from the result with the larger weight.
FeeResult blend(const FeeResult& a, const FeeResult& b, double w) {
  FeeResult r = w < 0.5 ? a : b;
  auto mix = [w](double x, double y) { return (1.0 - w) * x + w * y; };
  r.beta = mix(a.beta, b.beta);
  r.N_gamma = mix(a.N_gamma, b.N_gamma);
  r.N_c = mix(a.N_c, b.N_c);
  r.N_Q = mix(a.N_Q, b.N_Q);
  r.N_a = mix(a.N_a, b.N_a);
  r.force_per_width = mix(a.force_per_width, b.force_per_width);
  r.normal_per_width = mix(a.normal_per_width, b.normal_per_width);
  r.tangential_per_width = mix(a.tangential_per_width, b.tangential_per_width);
  r.delta_eff = mix(a.delta_eff, b.delta_eff);
  r.ca_eff = mix(a.ca_eff, b.ca_eff);
  r.v_bw = mix(a.v_bw, b.v_bw);
  r.Q = mix(a.Q, b.Q);
  r.wedge_length = mix(a.wedge_length, b.wedge_length);
  r.lever_fraction = mix(a.lever_fraction, b.lever_fraction);
  r.weight_share = mix(a.weight_share, b.weight_share);
  r.v_w = mix(a.v_w, b.v_w);
  r.beta_velocity = mix(a.beta_velocity, b.beta_velocity);
  r.velocity_converged = b.velocity_converged;
  return r;
}

}  // namespace

FeeResult solveFeeWithVelocity(const SoilParams& soil, const WedgeInput& in, const Vec2& v_b,
                               double beta_guess, VelocityBeta mode) {
  validate(soil, in);
  require(v_b.allFinite(), "slice velocity v_b must be finite [m/s]", v_b.norm());
  VelocitySolver vs{soil, in, v_b};
  const bool have_guess = std::isfinite(beta_guess) && beta_guess > 0.0;
  if (!(in.depth > 0.0)) return vs.at(have_guess ? beta_guess : 0.0);
  if (mode == VelocityBeta::Previous && have_guess) {
    FeeResult r = vs.at(beta_guess);
    r.velocity_iterations = vs.solves;
    return r;
  }
  if (mode == VelocityBeta::FixedPoint && have_guess) {
    FeeResult r = vs.fixedPoint(beta_guess);
    r.velocity_iterations = vs.solves;
    return r;
  }
  const FeeResult st = solveWithFactor(soil, in, 1.0, 0.0);  // the static wedge
  ++vs.solves;
  vs.static_wedge = &st;
  if (mode == VelocityBeta::FixedPoint) {
    FeeResult r = vs.fixedPoint(st.beta);
    r.velocity_iterations = vs.solves;
    return r;
  }
  const double F_sing = soil.k_sing * in.depth / soil.nominal_depth;
  const double x = st.singular || !(F_sing > 0.0) ? 1.0 : st.force_per_width / F_sing;
  const double t = std::clamp((x - detail::kStaticBlendStart) / (1.0 - detail::kStaticBlendStart), 0.0, 1.0);
  const double w = t * t * (3.0 - 2.0 * t);
  FeeResult r;
  if (w <= 0.0) {
    r = vs.at(st.beta);
  } else if (w >= 1.0) {
    r = vs.fixedPoint(st.beta);
  } else {
    const FeeResult a = vs.at(st.beta);
    r = blend(a, vs.fixedPoint(st.beta), w);
  }
  r.velocity_iterations = vs.solves;
  return r;
}

}  // namespace terracut
