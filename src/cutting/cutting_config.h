// Configuration of slicing, slope estimation and the FEE forces (keys cutting.*,
// docs/scene_keys.md).
#pragma once

namespace terracut {

/// Window of the slope-line fit per slice (docs/slope_estimation.md).
enum class SlopeWindowMode {
  Wedge,  ///< follows the slice's own wedge: its reach l sin rho plus a margin
  Fixed,  ///< the same for every slice (cutting.slope_march, cutting.slope_decay)
};

/// Which beta the slice velocity is decomposed with on (i_w(beta), i_b) for Eq. 3
/// (`cutting.velocity_beta`; docs/wedge_physics.md):
/// - Static: the beta of the static wedge (delta' = delta, c_a' = c_a), decomposed once.
///   The default: the paper's Eq. 3 modifies delta in an equilibrium solved for the wedge
///   sliding up the blade. Near the pole delta + rho + phi = pi, where that wedge collapses,
///   blended into FixedPoint (docs/wedge_physics.md "Static decomposition at the pole").
/// - Previous: the slice's beta of its last active step (Static when there is none).
/// - FixedPoint: beta and delta' iterated to consistency (the behaviour before issue 12).
enum class VelocityBeta { Static, Previous, FixedPoint };

struct CuttingConfig {
  bool enabled = true;                 ///< compute FEE forces
  double slice_width = 0.1;            ///< w_s [m]
  SlopeWindowMode slope_window = SlopeWindowMode::Wedge;  ///< cutting.slope_window
  double slope_margin = 3.0;           ///< wedge window: march beyond the wedge's reach [dx]
  double slope_decay_fraction = 1.0 / 3.0;  ///< wedge window: decay length / wedge reach [-]
  double slope_decay = 0.5;            ///< fixed window: weight decay length of the slope-line fit [m]
  double slope_march = 3.0;            ///< fixed window: how far the march may go from the tool [m]; also the buried tool's probe
  bool log_slices = false;             ///< per-slice records in forces.json
  VelocityBeta velocity_beta = VelocityBeta::Static;  ///< beta of the Eq. 3 velocity decomposition
};

}  // namespace terracut
