// Configuration of slicing, slope estimation and the FEE forces (keys cutting.*,
// docs/scene_keys.md).
#pragma once

namespace terracut {

struct CuttingConfig {
  bool enabled = true;                 ///< compute FEE forces
  double slice_width = 0.1;            ///< w_s [m]
  double slope_decay = 0.5;            ///< weight decay length of the slope-line fit [m]
  double slope_march = 3.0;            ///< how far the march may go from the tool [m]
  bool log_slices = false;             ///< per-slice records in forces.json
};

}  // namespace terracut
