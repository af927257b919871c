// Wall-clock bookkeeping of the step phases. Only for timings.json / summary.json: nothing
// in the physics reads a clock (docs/model.md section 1, determinism).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/stopwatch.h"

namespace terracut {

/// Per-step times of named phases [ms]. beginStep() opens a new row; add() accumulates
/// into the current row. One double per phase and step (a column per phase): rows of
/// std::map took about 1 kB per step, four times what the memory estimate charged
/// (kTimingBytesPerStep), so a long run outgrew --max-memory.
class PhaseTimings {
 public:
  void beginStep();
  void add(const std::string& phase, double ms);
  /// {"phases": [...], "steps": [[ms per phase]...]}
  nlohmann::json perStepJson() const;
  /// {phase: {"median_ms", "max_ms", "mean_ms", "total_ms"}}
  nlohmann::json statsJson() const;
  /// Median per step of the sum of the given phases [ms].
  double medianOfSum(const std::vector<std::string>& phases) const;

 private:
  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;  ///< columns_[phase][step] [ms]
  size_t rows_ = 0;
};

}  // namespace terracut
