// Internals of the FEE solver (cutting/fee.h), exposed for the tests and the benchmark:
// the wedge force F(beta) of Eq. 1-2 with its derivative, the trial-wedge minimiser and the
// root finder shared by the minimiser and the velocity fixed point.
#pragma once

#include <cmath>

#include "cutting/fee.h"

namespace terracut::detail {

/// Number of uniform samples of F over the beta interval before the local refinement. 48
/// resolves every minimum seen on the property grid (rho 1-179 deg, alpha +-45 deg) with
/// brackets of width < 0.13 rad.
inline constexpr int kBetaSamples = 48;
/// The search runs over [eta, 1 - eta] * beta_max: both ends of the open interval are poles
/// of Eq. 2 (sin beta -> 0, sin(delta'+rho+phi+beta) -> 0).
inline constexpr double kEndMargin = 1e-9;
/// An interval (0, beta_max) shorter than this [rad] counts as empty (singular): F there is
/// at least of order gamma d^2 / beta_max, i.e. far beyond any sensible cap.
inline constexpr double kMinInterval = 1e-9;
/// rho below this [rad] is evaluated at this value: cot rho and 1/sin rho stay finite.
inline constexpr double kMinRho = 1e-9;
/// |sin(rho + beta)| below this: i_w and i_b are parallel and the reciprocal basis does not
/// exist; b falls back to the orthogonal projection v_b . i_b.
inline constexpr double kDegenerateBasis = 1e-12;
/// c1 |v| at the incipient speed of an attempted motion (incipientSpeed = this / c1): 10,
/// i.e. 0.1 m/s for the default c1 = 100 s/m, well below the paper's tool speeds (0.5-1 m/s).
inline constexpr double kIncipientArgument = 10.0;
/// Static decomposition near the pole (fee.cpp): the Static result is blended into the
/// fixed point's as the static wedge's force rises from this fraction of the cap to the cap.
inline constexpr double kStaticBlendStart = 0.5;
/// Fixed point of the velocity effect: tolerance on beta [rad] and iteration limit.
inline constexpr double kFixedPointTol = 1e-9;
inline constexpr int kFixedPointMaxIter = 12;

/// Eq. 2a/2b evaluated literally as the paper prints them (delta here is delta').
struct NFactors {
  double N_gamma = 0.0, N_c = 0.0, N_Q = 0.0, N_a = 0.0;  ///< [-]
};
NFactors paperNFactors(double alpha, double rho, double phi, double delta, double beta);

/// The wedge of one solve with everything that does not depend on beta precomputed.
/// F(beta) = A(beta) / D(beta) with D = sin(delta'+rho+phi+beta) = sin(beta_max - beta),
/// which is evaluated in the second form so that D > 0 on the whole interval even where it
/// is below the round-off of the first form.
struct Wedge {
  double beta_max = 0.0;   ///< pi - (delta' + rho + phi) [rad]
  double g2 = 0.0;         ///< gamma d^2 / 2 [N/m]
  double cdcos = 0.0;      ///< c d cos(phi) [N/m]
  double Q = 0.0;          ///< surcharge independent of beta [N/m]
  double d = 0.0;          ///< depth [m]
  double q_pressure = 0.0; ///< uniform surcharge pressure on L [Pa]
  const SurchargeProfile* profile = nullptr;  ///< load lying on L (may be null)
  double ka = 0.0;         ///< c_a' d / sin(rho) [N/m]
  double cot_rho = 0.0;    ///< [-]
  double s_ap = 0.0, c_ap = 0.0;  ///< sin, cos of alpha + phi
  double s_rp = 0.0, c_rp = 0.0;  ///< sin, cos of rho + phi
};
Wedge makeWedge(const SoilParams& soil, const WedgeInput& in, double rho, double delta_eff,
                double ca_eff);

/// Surcharge carried by the trial wedge beta [N/m]: Q + q_pressure l + profile(l),
/// l = d (cot rho + cot beta); `dQ` (may be null) receives dQ/dbeta [N/m/rad].
double wedgeSurcharge(const Wedge& w, double beta, double* dQ);
/// The same with sin(beta) and cos(beta) given.
double wedgeSurchargeAt(const Wedge& w, double sb, double cb, double* dQ);
/// F(beta) [N/m], Eq. 1 before the cap and the clamp.
double wedgeForce(const Wedge& w, double beta);
/// The same with sin(beta), cos(beta) and D = sin(beta_max - beta) given.
double wedgeForceAt(const Wedge& w, double sb, double cb, double D);
/// f[k] = F(lo + k step) for k < K - 1 and f[K - 1] = F(hi): the minimiser's samples, with
/// the sines and cosines advanced by angle addition (fee.cpp).
void sampleWedgeForces(const Wedge& w, double lo, double step, double hi, int K, double* f);
/// A' D - A D' [N/m]: dF/dbeta times D^2 > 0, so it has the sign of dF/dbeta.
double wedgeSlope(const Wedge& w, double beta);
/// The trial wedge: argmin of F over [eta, 1 - eta] beta_max (kBetaSamples samples, then a
/// Brent root of the slope in the best bracket, Brent's minimiser where the slope does not
/// bracket). Requires beta_max >= kMinInterval.
double minimizeWedge(const Wedge& w);

/// Brent's root finder (Brent 1973, as in Numerical Recipes' zbrent) on [a, b] with
/// fa = f(a), fb = f(b) of opposite signs (or one of them 0). Returns x with |bracket| <= xtol.
template <class Fn>
double brentZero(Fn&& f, double a, double b, double fa, double fb, double xtol, int max_iter) {
  if (fa == 0.0) return a;
  if (fb == 0.0) return b;
  double c = b, fc = fb, d = b - a, e = d;
  for (int it = 0; it < max_iter; ++it) {
    if ((fb > 0.0 && fc > 0.0) || (fb < 0.0 && fc < 0.0)) {
      c = a;
      fc = fa;
      e = d = b - a;
    }
    if (std::fabs(fc) < std::fabs(fb)) {
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
    }
    const double tol = 4.0e-16 * std::fabs(b) + 0.5 * xtol;
    const double m = 0.5 * (c - b);
    if (std::fabs(m) <= tol || fb == 0.0) return b;
    if (std::fabs(e) >= tol && std::fabs(fa) > std::fabs(fb)) {
      const double s = fb / fa;
      double p, q;
      if (a == c) {
        p = 2.0 * m * s;
        q = 1.0 - s;
      } else {
        const double qq = fa / fc, r = fb / fc;
        p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
        q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0.0) q = -q;
      p = std::fabs(p);
      const double min1 = 3.0 * m * q - std::fabs(tol * q), min2 = std::fabs(e * q);
      if (2.0 * p < (min1 < min2 ? min1 : min2)) {
        e = d;
        d = p / q;
      } else {
        d = m;
        e = d;
      }
    } else {
      d = m;
      e = d;
    }
    a = b;
    fa = fb;
    b += std::fabs(d) > tol ? d : (m > 0.0 ? tol : -tol);
    fb = f(b);
  }
  return b;
}

}  // namespace terracut::detail
