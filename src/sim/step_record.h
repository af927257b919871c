// Parts of one step's forces.json record (docs/outputs.md): every double passes through
// finite(), which turns a NaN or infinity into 0 and counts it, so that no NaN reaches a log
// and a repair is visible in the record ("nonfinite_repaired").
#pragma once

#include <map>

#include <nlohmann/json.hpp>

#include "core/tool_state.h"
#include "cutting/cutting_model.h"

namespace terracut {

class StepRecordBuilder {
 public:
  double finite(double x);
  nlohmann::json vec(const Vec3& v);
  nlohmann::json tool(const ToolState& s);
  nlohmann::json fee(const CuttingResult& c);
  /// Mean Q of the active slices, the load the wedges carry (sum Q(beta) times the slice
  /// width, along gravity), the load on the footprints `q` [N/m per slice index] for the next
  /// step, and the weight of all live particles [N].
  nlohmann::json surcharge(const CuttingResult& c, const std::map<int, double>& q, const Vec3& gravity,
                           double particle_weight);
  nlohmann::json slices(const CuttingResult& c);
  int repairs() const { return repairs_; }

 private:
  int repairs_ = 0;
};

}  // namespace terracut
