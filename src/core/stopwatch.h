// Wall-clock timing for reports only (timings.json, summary.json, bench/): nothing in the
// physics reads a clock (docs/model.md section 1, determinism).
#pragma once

#include <chrono>
#include <vector>

namespace terracut {

/// Wall time since construction or the last restart(), on the monotonic steady clock.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  /// Elapsed wall time [ms].
  double ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }
  /// Elapsed wall time [s].
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// Median of v (mean of the two middle values for an even count); 0 for an empty v.
double median(std::vector<double> v);

}  // namespace terracut
