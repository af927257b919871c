// Soil strength and FEE model parameters (keys soil.*, docs/scene_keys.md; docs/model.md
// section 4). Angles in radians; the scene file gives them in degrees (soil.phi_deg,
// soil.delta_deg) and the defaults below are exactly the radians of those degree values.
#pragma once

namespace terracut {

struct SoilParams {
  static constexpr double kDeg = 3.14159265358979323846 / 180.0;  ///< [rad/deg]
  double gamma = 17658.0;       ///< specific weight gamma [N/m^3]
  double phi = 35.0 * kDeg;     ///< internal friction angle phi [rad] (35 deg)
  double c = 0.0;               ///< cohesion c [Pa]
  double delta = 20.0 * kDeg;   ///< tool/soil friction angle delta [rad] (20 deg)
  double ca = 0.0;              ///< tool/soil adhesion c_a [Pa]
  double c1 = 100.0;            ///< velocity smoothing c_1 of Eq. 3 [s/m]
  double k_sing = 1.0e6;        ///< singular resistance at the nominal depth [N/m]
  double nominal_depth = 1.0;   ///< depth at which the singular resistance is k_sing [m]
};

}  // namespace terracut
