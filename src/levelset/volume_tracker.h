// Soil volume of the grid kept up to date cheaply: the volume of each block (by the chosen
// estimator, Eq. 4 or the centred cell fraction) is cached with the block's version, and
// update() re-sums only the blocks whose version changed. This makes the logged soil volume
// a real measurement of the level set every step, not bookkeeping.
#pragma once

#include <vector>

#include "levelset/sparse_grid.h"
#include "levelset/volume.h"

namespace terracut {

class VolumeTracker {
 public:
  VolumeTracker(const SparseGrid& grid, VolumeEstimator estimator);
  /// Re-sum the changed blocks; returns the total soil volume [m^3].
  double update(const SparseGrid& grid);
  double total() const { return double(total_); }  ///< [m^3]

 private:
  double blockVolume(const SparseGrid& grid, int bi, int bj, int bk) const;
  VolumeEstimator estimator_;
  std::vector<double> block_volume_;    ///< [m^3]
  std::vector<uint32_t> block_version_;
  std::vector<uint8_t> block_state_;
  long double total_ = 0.0;             ///< [m^3]
  uint64_t seen_version_ = ~uint64_t(0);
  uint64_t cursor_ = 0;            ///< grid change-log position of the last update
  bool cursor_valid_ = false;
  std::vector<int32_t> changed_;   ///< scratch
};

}  // namespace terracut
