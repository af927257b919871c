#include "sim/timing.h"

#include <algorithm>

namespace terracut {

void PhaseTimings::beginStep() {
  ++rows_;
  for (auto& c : columns_) c.push_back(0.0);
}

void PhaseTimings::add(const std::string& phase, double ms) {
  if (rows_ == 0) beginStep();
  const auto it = std::find(names_.begin(), names_.end(), phase);
  if (it == names_.end()) {
    // A phase first timed in a later step took 0 in the earlier ones.
    names_.push_back(phase);
    columns_.emplace_back(rows_, 0.0);
    columns_.back().back() += ms;
    return;
  }
  columns_[size_t(it - names_.begin())].back() += ms;
}

nlohmann::json PhaseTimings::perStepJson() const {
  nlohmann::json steps = nlohmann::json::array();
  for (size_t r = 0; r < rows_; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (const auto& c : columns_) row.push_back(c[r]);
    steps.push_back(std::move(row));
  }
  return {{"unit", "ms"}, {"phases", names_}, {"steps", steps}};
}

nlohmann::json PhaseTimings::statsJson() const {
  nlohmann::json out = nlohmann::json::object();
  for (size_t p = 0; p < names_.size(); ++p) {
    const std::vector<double>& v = columns_[p];
    double total = 0.0, mx = 0.0;
    for (const double x : v) {
      total += x;
      mx = std::max(mx, x);
    }
    out[names_[p]] = {{"median_ms", median(v)}, {"max_ms", mx},
                      {"mean_ms", v.empty() ? 0.0 : total / double(v.size())}, {"total_ms", total}};
  }
  return out;
}

double PhaseTimings::medianOfSum(const std::vector<std::string>& phases) const {
  std::vector<double> v(rows_, 0.0);
  for (const auto& p : phases) {
    const auto it = std::find(names_.begin(), names_.end(), p);
    if (it == names_.end()) continue;
    const std::vector<double>& c = columns_[size_t(it - names_.begin())];
    for (size_t r = 0; r < rows_; ++r) v[r] += c[r];
  }
  return median(v);
}

}  // namespace terracut
