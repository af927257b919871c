// The Fundamental Equation of Earthmoving (Reece 1964) with trial wedges (McKyes 1985) as
// the paper writes it (Eq. 1-3), per unit tool width, for one 2D slice. Geometry and signs:
// docs/model.md sections 3 and 5.
#pragma once

#include <string>
#include <vector>

#include "core/types.h"
#include "cutting/cutting_config.h"
#include "cutting/soil_params.h"

namespace terracut {

/// "static", "previous", "fixed_point".
const char* velocityBetaName(VelocityBeta mode);
/// Inverse of velocityBetaName; throws Error naming `key` for any other text.
VelocityBeta parseVelocityBeta(const std::string& text, const std::string& key);

/// Vertical surcharge load lying on the slope line L of one slice, per unit width, as a
/// function of the distance l along L from the tool line [m] (docs/wedge_physics.md): a
/// trial wedge of length l(beta) = d (cot rho + cot beta) carries load(l(beta)).
/// Piecewise linear: `cumulative[k]` [N/m] is the load on [0, k * bin] [m]; beyond the last
/// point the load stays at the total (nothing is known past the reach).
struct SurchargeProfile {
  double bin = 0.1;                ///< bin length along L [m], > 0
  std::vector<double> cumulative;  ///< cumulative load per width [N/m], cumulative[0] = 0
  /// Load per width on [0, l] [N/m].
  double load(double l) const;
  /// d load / d l [N/m^2] (the bin's load per length; 0 outside the bins).
  double rate(double l) const;
  double total() const { return cumulative.empty() ? 0.0 : cumulative.back(); }
};


/// Geometric inputs of one wedge (docs/model.md section 3).
struct WedgeInput {
  double alpha = 0.0;   ///< soil slope inclination alpha [rad], positive when rising away from the tool
  double rho = 0.0;     ///< tool/soil angle rho [rad], measured inside the soil
  double depth = 0.0;   ///< tool penetration d [m], perpendicular to the slope line
  double Q = 0.0;       ///< surcharge per unit width Q [N/m], independent of beta
  /// Uniform surcharge pressure on the wedge's surface [Pa] (per unit length of L): adds
  /// Q(beta) = q_pressure d (cot rho + cot beta) inside the minimisation (Reece's q d N_q).
  double q_pressure = 0.0;
  /// Surcharge load lying on L (not owned; may be null): adds profile->load(l(beta)).
  const SurchargeProfile* profile = nullptr;
};

struct FeeResult {
  double beta = 0.0;             ///< failure plane angle from the slope line [rad]
  double N_gamma = 0.0, N_c = 0.0, N_Q = 0.0, N_a = 0.0;  ///< Eq. 2a/2b at beta
  double force_per_width = 0.0;  ///< F [N/m] after the cap and the clamp
  double normal_per_width = 0.0;      ///< F cos(delta') [N/m], resisting the cut
  double tangential_per_width = 0.0;  ///< (force on tool) . i_b [N/m], positive up the tool
  double delta_eff = 0.0;        ///< delta' of Eq. 3 [rad]
  double ca_eff = 0.0;           ///< c_a' of Eq. 3 [Pa]
  double v_bw = 0.0;             ///< v_bw . i_b used for Eq. 3 [m/s]
  bool singular = false;         ///< the cap F_sing was used (delta'+rho+phi >= pi or F > cap)
  bool clamped_negative = false; ///< the model gave F < 0 (strong adhesion) and it was clamped to 0
  bool active = false;           ///< depth > 0
  double Q = 0.0;                ///< surcharge per width the optimum carries, Q(beta) [N/m]
  double wedge_length = 0.0;     ///< l(beta) = d (cot rho + cot beta) along L [m]
  /// Application point of the slice force along the submerged tool segment, as a fraction
  /// of its length from the tip: the weight term's triangular pressure acts at 1/3, the
  /// uniform terms (cohesion, surcharge, adhesion) at 1/2 (docs/wedge_physics.md); 1/2 when
  /// the cap is used or F = 0. In [0, 1].
  double lever_fraction = 0.5;
  /// Share of F carried by the weight term gamma d^2 N_gamma (the rest is uniform along the
  /// blade) [-]; 0 when the cap is used or F = 0. The 3D caller needs it to place the force
  /// on a buried tool, whose contact is only part of the submerged segment.
  double weight_share = 0.0;
  // Added by the fee implementation (solveFeeWithVelocity only; solveFee leaves the defaults).
  double v_w = 0.0;              ///< a of v_b = a i_w + b i_b: the wedge's speed along i_w [m/s]
  double beta_velocity = 0.0;    ///< the beta the velocity was decomposed with [rad]
  double passive_gate = 1.0;     ///< approach gate g of gateOnApproach in [0, 1] (1: not gated)
  int velocity_iterations = 0;   ///< wedge solves spent on the beta / delta' fixed point
  bool velocity_converged = true;  ///< the fixed point was met to 1e-9 rad (see fee.cpp)
};

/// Solve one wedge with a given blade/wedge relative speed v_bw . i_b [m/s] (Eq. 3 applied
/// directly; `terracut fee --v_bw`).
FeeResult solveFee(const SoilParams& soil, const WedgeInput& in, double v_bw_dot_ib);
/// The static wedge: delta' = delta, no velocity effect (the wedge VelocityBeta::Static
/// decomposes the velocity with; also a slice's first slope window, cutting_model.cpp).
FeeResult solveStaticFee(const SoilParams& soil, const WedgeInput& in);

/// Solve one wedge for a slice velocity v_b given in slice coordinates (h, u) [m/s]: the
/// velocity is decomposed on (i_w(beta), i_b) by the reciprocal basis (Eq. 3) and beta and
/// delta' are made consistent by the fixed-point iteration documented in fee.cpp, started
/// at `beta_guess` [rad] (the slice's previous beta, or <= 0 for none). `mode` selects the
/// beta of the decomposition (VelocityBeta); the 2D default keeps the fixed point. Static
/// (and Previous without a history) is blended into the fixed point as the static wedge's
/// force rises from half the cap to the cap (fee.cpp; docs/wedge_physics.md "Static
/// decomposition at the pole").
FeeResult solveFeeWithVelocity(const SoilParams& soil, const WedgeInput& in, const Vec2& v_b,
                               double beta_guess, VelocityBeta mode = VelocityBeta::FixedPoint);

/// Issue 12 (docs/wedge_physics.md): a slice that does not push into the soil in front of it
/// (wedge speed a = r.v_w <= 0: pulling back, or sliding along its own plane) fails no soil.
/// The passive part F (normal F cos delta', friction F sin delta') is scaled by
/// g = max(0, tanh(c1 a)), Eq. 3's smoothing applied to the approach speed (continuous at
/// a = 0); the adhesion term c_a' d / sin rho (the blade dragging soil) is kept. c1 [s/m].
FeeResult gateOnApproach(const FeeResult& r, double c1);

/// Issue 12 item 5 (docs/wedge_physics.md "A dynamic tool at rest"): the slice velocity
/// [m/s] at which Eq. 3 is evaluated for a motion that is only attempted (a dynamic tool at
/// rest or slow): v_b itself when |v_b| >= incipientSpeed(c1), else v_b's direction at that
/// speed. Eq. 3's tanh regularises the sign of the relative slip; the attempted speed's size
/// is a numerical artefact (dt times the free acceleration), its direction is not. v_b
/// unchanged for c1 = 0 (no velocity effect) or v_b = 0 (nothing attempted). c1 [s/m].
Vec2 incipientVelocity(const Vec2& v_b, double c1);
/// kIncipientArgument / c1 [m/s]: where tanh(c1 |v| b_hat) is within 4e-4 of the sign for a
/// relative slip of at least 0.42 of the speed (b_hat, a horizontal push on a 60 deg blade);
/// infinite for c1 = 0.
double incipientSpeed(double c1);

/// Upper end of the trial wedges' beta interval [rad]: min(beta_max_fee, pi - rho), with
/// beta_max_fee = pi - (delta' + rho + phi) the pole of Eq. 2 and pi - rho the wedge's own
/// geometry: the wedge (tool, slope line, failure plane) has angles rho, beta and
/// pi - rho - beta, so it has positive area only for beta < pi - rho. The first is the smaller
/// unless delta' < -phi (docs/slope_estimation.md).
double betaUpperBound(double rho, double beta_max_fee);

/// Unit vectors of the slice (docs/model.md section 3) in (h, u) coordinates.
Vec2 toolLineUp(double alpha, double rho);            ///< i_b
Vec2 toolFrontNormal(double alpha, double rho);       ///< n, into the soil
Vec2 failurePlaneUp(double alpha, double beta);       ///< i_w

// ---- added by the fee implementation ------------------------------------------------------

/// b of v_b = a i_w + b i_b (reciprocal basis of (i_w(beta), i_b), Eq. 3) [m/s], i.e.
/// v_bw . i_b. Where i_w is parallel to i_b (|sin(rho + beta)| < 1e-12) the basis does not
/// exist and the orthogonal projection v_b . i_b is returned instead.
double bladeWedgeSpeed(const Vec2& v_b, double alpha, double rho, double beta);
/// a of v_b = a i_w + b i_b [m/s]: the wedge's speed along its failure plane (> 0 when the
/// slice pushes into the soil). v_b . i_w where the basis does not exist.
double wedgeSpeed(const Vec2& v_b, double alpha, double rho, double beta);

/// The force on the tool per unit width in slice coordinates (h, u) [N/m] (docs/model.md section 5):
/// -(F (cos delta' n - sin delta' i_b) - (c_a' d / sin rho) i_b)
///   = -normal_per_width n + tangential_per_width i_b.
/// Multiply by the slice width w_s for the slice force. Zero for an inactive slice.
Vec2 toolForcePerWidth(const FeeResult& r, const WedgeInput& in);

/// Length of the submerged tool segment [m]: d / sin(rho) for d > 0, else 0. The 3D caller
/// applies the slice force at tip + FeeResult::lever_fraction * submergedToolLength(in) * i_b
/// (each FEE term at its own resultant: weight at 1/3 from the tip, uniform terms at 1/2;
/// docs/wedge_physics.md).
double submergedToolLength(const WedgeInput& in);

}  // namespace terracut
