// Small shared helpers of the FEE tests: degrees and wedge inputs.
#pragma once

#include "cutting/fee.h"

namespace terracut::test {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDeg = kPi / 180.0;  ///< [rad/deg]

/// A wedge of docs/model.md section 3 from angles in degrees, depth d [m] and surcharge Q [N/m].
inline WedgeInput wedgeDeg(double alpha_deg, double rho_deg, double d, double Q) {
  WedgeInput in;
  in.alpha = alpha_deg * kDeg;
  in.rho = rho_deg * kDeg;
  in.depth = d;
  in.Q = Q;
  return in;
}

}  // namespace terracut::test
