#include "sim/step_record.h"

#include <cmath>

namespace terracut {

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;
}

double StepRecordBuilder::finite(double x) {
  if (std::isfinite(x)) return x;
  ++repairs_;
  return 0.0;
}

nlohmann::json StepRecordBuilder::vec(const Vec3& v) {
  return nlohmann::json::array({finite(v.x()), finite(v.y()), finite(v.z())});
}

nlohmann::json StepRecordBuilder::tool(const ToolState& s) {
  const Quat& q = s.pose.rotation;
  return {{"position", vec(s.pose.position)},
          {"velocity", vec(s.velocity)},
          {"angular_velocity", vec(s.angular_velocity)},
          {"quat_wxyz", nlohmann::json::array({q.w(), q.x(), q.y(), q.z()})}};
}

nlohmann::json StepRecordBuilder::fee(const CuttingResult& c) {
  return {{"force", vec(c.force)},
          {"torque", vec(c.torque)},
          {"normal", finite(c.normal)},
          {"tangential", finite(c.tangential)},
          {"depth_mean", finite(c.depth_mean)},
          {"rho_mean_deg", finite(c.rho_mean * kRadToDeg)},
          {"alpha_mean_deg", finite(c.alpha_mean * kRadToDeg)},
          {"delta_eff_mean_deg", finite(c.delta_eff_mean * kRadToDeg)},
          {"slices_active", c.slices_active},
          {"slices_singular", c.slices_singular}};
}

nlohmann::json StepRecordBuilder::surcharge(const CuttingResult& c, const std::map<int, double>& q,
                                            const Vec3& gravity, double particle_weight) {
  double q_mean = 0.0;
  int q_n = 0;
  for (const auto& s : c.slices)
    if (s.active) q_mean += s.Q, ++q_n;
  // The surcharge's load on this step's wedges: sum of Q(beta) times the slice width, along
  // gravity; and the load lying on the footprints (up to the march) for the next step
  // (docs/wedge_physics.md).
  double q_total = 0.0, q_footprint = 0.0;
  for (const auto& s : c.slices)
    if (s.active) q_total += s.Q * s.width;
  for (const auto& s : c.slices) {
    const auto it = q.find(s.index);
    if (s.active && it != q.end()) q_footprint += it->second * s.width;
  }
  const Vec3 g_dir = gravity.norm() > 0 ? Vec3(gravity.normalized()) : Vec3(0, 0, -1);
  return {{"Q_mean", finite(q_n ? q_mean / q_n : 0.0)},
          {"force", vec(q_total * g_dir)},
          {"footprint_force", vec(q_footprint * g_dir)},
          {"particle_weight", finite(particle_weight)}};
}

nlohmann::json StepRecordBuilder::slices(const CuttingResult& c) {
  nlohmann::json sl = nlohmann::json::array();
  for (const auto& s : c.slices) {
    sl.push_back({{"index", s.index},
                  {"centre", vec(s.centre)},
                  {"alpha_deg", finite(s.alpha * kRadToDeg)},
                  {"rho_deg", finite(s.rho * kRadToDeg)},
                  {"depth", finite(s.depth)},
                  {"width", finite(s.width)},
                  {"submerged_length", finite(s.submerged_length)},
                  {"beta_deg", finite(s.beta * kRadToDeg)},
                  {"delta_eff_deg", finite(s.delta_eff * kRadToDeg)},
                  {"Q", finite(s.Q)},
                  {"v_bw", finite(s.v_bw)},
                  {"force", vec(s.force)},
                  {"application_point", vec(s.application_point)},
                  {"normal", finite(s.normal)},
                  {"tangential", finite(s.tangential)},
                  {"line", nlohmann::json::array({vec(s.line_a), vec(s.line_b)})},
                  {"samples", s.samples},
                  {"wedge_length", finite(s.wedge_length)},
                  {"footprint_beta_deg", finite(s.footprint_beta * kRadToDeg)},
                  {"window_march", finite(s.window_march)},
                  {"window_decay", finite(s.window_decay)},
                  {"active", s.active},
                  {"singular", s.singular},
                  {"beta_at_bound", s.beta_at_bound},
                  {"alpha_clamped", s.alpha_clamped},
                  {"clamped_negative", s.clamped_negative}});
  }
  return sl;
}

}  // namespace terracut
