#include "sim/timing.h"

#include <algorithm>

namespace terracut {

void PhaseTimings::beginStep() { rows_.emplace_back(); }

void PhaseTimings::add(const std::string& phase, double ms) {
  if (rows_.empty()) rows_.emplace_back();
  if (std::find(names_.begin(), names_.end(), phase) == names_.end()) names_.push_back(phase);
  rows_.back()[phase] += ms;
}

nlohmann::json PhaseTimings::perStepJson() const {
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& row : rows_) {
    nlohmann::json r = nlohmann::json::array();
    for (const auto& n : names_) {
      auto it = row.find(n);
      r.push_back(it == row.end() ? 0.0 : it->second);
    }
    steps.push_back(std::move(r));
  }
  return {{"unit", "ms"}, {"phases", names_}, {"steps", steps}};
}

nlohmann::json PhaseTimings::statsJson() const {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& n : names_) {
    std::vector<double> v;
    double total = 0.0, mx = 0.0;
    for (const auto& row : rows_) {
      auto it = row.find(n);
      const double x = it == row.end() ? 0.0 : it->second;
      v.push_back(x);
      total += x;
      mx = std::max(mx, x);
    }
    out[n] = {{"median_ms", median(v)}, {"max_ms", mx},
              {"mean_ms", v.empty() ? 0.0 : total / double(v.size())}, {"total_ms", total}};
  }
  return out;
}

double PhaseTimings::medianOfSum(const std::vector<std::string>& phases) const {
  std::vector<double> v;
  for (const auto& row : rows_) {
    double s = 0.0;
    for (const auto& p : phases) {
      auto it = row.find(p);
      if (it != row.end()) s += it->second;
    }
    v.push_back(s);
  }
  return median(v);
}

}  // namespace terracut
