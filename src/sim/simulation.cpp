#include "sim/simulation.h"

#include <cmath>

#include "core/error.h"
#include "mesh/chunked_mesher.h"
#include "particles/particle_system.h"
#include "particles/surcharge.h"
#include "sim/dynamic_tool.h"
#include "sim/scene_setup.h"

namespace terracut {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

/// Finite or 0: a NaN must never reach a log (SPEC: no NaN anywhere); the step record also
/// counts such repairs so that they are visible rather than hidden.
double finite(double x, int* repairs) {
  if (std::isfinite(x)) return x;
  ++*repairs;
  return 0.0;
}

}  // namespace

Simulation::Simulation(const Scene& scene, const SimulationOptions& options)
    : scene_(scene), options_(options) {
  step_count_ = static_cast<int>(scene_.stepCount());  // <= kMaxSteps (scene.h), fits an int
  grid_ = std::make_unique<SparseGrid>(scene_.grid.min, scene_.grid.max, scene_.grid.dx);
  {
    const auto terrain = makeTerrain(scene_.terrain, &scene_.grid);
    fillGrid(*grid_, *terrain);
  }
  tool_ = makeTool(scene_.tool.shape);
  if (scene_.tool.motion.type == "dynamic") {
    dynamic_ = std::make_unique<DynamicTool>(scene_.tool.motion, *tool_, scene_.tool.pose.pose(), scene_.gravity);
    const Aabb b = tool_->localBounds();
    tool_reach_ = b.lo.cwiseAbs().cwiseMax(b.hi.cwiseAbs()).norm();
    tool_state_ = dynamic_->state();
  } else {
    motion_ = makeMotion(scene_.tool.motion, scene_.tool.pose.pose());
    tool_state_ = motion_->state(0.0);
  }
  volume_ = std::make_unique<VolumeTracker>(*grid_, scene_.grid.volume);
  initial_volume_ = volume_->total();
  soil_volume_ = initial_volume_;
  if (scene_.cutting.enabled)
    cutting_model_ = std::make_unique<CuttingModel>(scene_.soil, scene_.cutting, *tool_);
  // Carve the tool's initial placement as step 0 so that a tool that starts buried does
  // not count its own footprint as the first step's cut.
  carve_ = carve(*grid_, *tool_, tool_state_.pose, tool_state_.pose, CarveOptions{scene_.grid.volume});
  initial_carve_volume_ = carve_.removed_volume;
  removed_total_ = carve_.removed_volume;
  soil_volume_ = volume_->update(*grid_);
  if (options_.need_mesh || scene_.particles.enabled) {
    mesher_ = std::make_unique<ChunkedMesher>();
    mesher_->update(*grid_);
  }
  if (scene_.particles.enabled) {
    particles_ = std::make_unique<ParticleSystem>(scene_.particles, scene_.gravity, *grid_, scene_.grid.volume);
    // The tool's initial footprint is soil too: it waits in the reservoirs for a wedge.
    pending_initial_ = carve_.removed_volume;
  }
}

Simulation::~Simulation() = default;

void Simulation::step() {
  if (done()) throw Error("simulation: step() after the last step");
  timings_.beginStep();
  const double t1 = (step_ + 1) * scene_.dt;

  Stopwatch sw;
  ToolState next;
  if (dynamic_) {
    dynamic_->setResistance(resist_force_, resist_torque_);
    if (particles_)
      dynamic_->setExternalLoad(particles_->toolForce(), particles_->toolTorque(tool_state_.pose.position));
    next = dynamic_->step(scene_.dt);
  } else {
    next = motion_->state(t1);
  }
  timings_.add("tool", sw.ms());

  sw.restart();
  CarveOptions copt;
  copt.estimator = scene_.grid.volume;
  carve_ = carve(*grid_, *tool_, tool_state_.pose, next.pose, copt);
  const Vec3 prev_position = tool_state_.pose.position;
  const Quat prev_rotation = tool_state_.pose.rotation;
  tool_state_ = next;
  removed_total_ += carve_.removed_volume;
  timings_.add("carve", sw.ms());

  if (cutting_model_) {
    CuttingStepInput in;
    in.pose = tool_state_.pose;
    in.velocity = tool_state_.velocity;
    in.angular_velocity = tool_state_.angular_velocity;
    in.gravity = scene_.gravity;
    in.surcharge = surcharge_.empty() ? nullptr : &surcharge_;
    cutting_ = cutting_model_->evaluate(*grid_, carve_, in);
    timings_.add("overlap", cutting_.ms_overlap);
    timings_.add("slope", cutting_.ms_slope);
    timings_.add("fee", cutting_.ms_fee);
  }
  if (dynamic_) {
    // Soil failure bounds for the next step (sim/dynamic_tool.h): the FEE of the last step
    // that cut; zero once the tool moves without touching soil; kept while it is halted.
    // "Moved" must be a real move (1e-3 dx, rotations counted at the tool's farthest
    // point): a halted tool still jitters by Bullet's single-precision round-off (~1e-8 m),
    // which changes a handful of vertices by float noise; the overlap analysis then sees a
    // sliver of the wedge (2 of 10 slices) and a fraction of the force, and taking that as
    // the bound let a halted tool lurch forward every other step.
    const double moved = (tool_state_.pose.position - prev_position).norm() +
                         prev_rotation.angularDistance(tool_state_.pose.rotation) * tool_reach_;
    if (moved > 1e-3 * scene_.grid.dx) {
      if (cutting_.slices_active > 0) {
        resist_force_ = cutting_.force;
        resist_torque_ = cutting_.torque;
      } else {
        resist_force_.setZero();
        resist_torque_.setZero();
      }
    }
  }

  if (mesher_) {
    sw.restart();
    mesher_->update(*grid_);
    for (const auto& k : mesher_->changedChunks()) chunk_revision_[k] = ++revision_counter_;
    timings_.add("mesh", sw.ms());
  }

  if (particles_) {
    sw.restart();
    particles_->syncTerrain(*mesher_);
    particles_->setTool(*tool_, tool_state_);
    std::map<int, double> removed = removedVolumePerSlice(
        carve_, tool_state_.pose.position, cutting_.slices, tool_state_.pose.dirToWorld(Vec3::UnitX()),
        scene_.cutting.slice_width);
    if (pending_initial_ > 0.0 && !cutting_.slices.empty()) {
      // Spread the initial footprint over this step's slices in proportion to their share.
      const double share = pending_initial_ / double(cutting_.slices.size());
      for (const auto& sl : cutting_.slices) removed[sl.index] += share;
      pending_initial_ = 0.0;
    }
    particles_->deposit(cutting_.slices, removed, *grid_);
    particles_->step(scene_.dt, *grid_);
    surcharge_ = particles_->surcharge(cutting_.slices, scene_.cutting.slice_width);
    particle_peak_ = std::max(particle_peak_, particles_->count());
    timings_.add("particles", sw.ms());
  }

  sw.restart();
  soil_volume_ = volume_->update(*grid_);
  // Without particles the removed soil leaves the model: it is counted as "discarded" so
  // the budget still closes on the level set's own measurement.
  if (particles_) {
    particle_volume_ = particles_->volumes().particles() + pending_initial_;
    lost_volume_ = particles_->volumes().lost;
  }
  const double budget = budgetTotal();
  if (initial_volume_ > 0.0)
    max_budget_error_ = std::max(max_budget_error_, std::abs(budget - initial_volume_) / initial_volume_);
  timings_.add("volume", sw.ms());

  ++step_;
  sw.restart();
  steps_.push_back(stepRecord());
  timings_.add("log", sw.ms());
}

nlohmann::json Simulation::stepRecord() const {
  int repairs = 0;
  auto f = [&](double x) { return finite(x, &repairs); };
  auto fv = [&](const Vec3& v) { return nlohmann::json::array({f(v.x()), f(v.y()), f(v.z())}); };
  nlohmann::json r;
  r["step"] = step_;
  r["t"] = step_ * scene_.dt;
  r["tool"] = {{"position", fv(tool_state_.pose.position)},
               {"velocity", fv(tool_state_.velocity)},
               {"angular_velocity", fv(tool_state_.angular_velocity)},
               {"quat_wxyz", nlohmann::json::array({tool_state_.pose.rotation.w(), tool_state_.pose.rotation.x(),
                                                    tool_state_.pose.rotation.y(), tool_state_.pose.rotation.z()})}};
  const CuttingResult& c = cutting_;
  r["fee"] = {{"force", fv(c.force)},
              {"torque", fv(c.torque)},
              {"normal", f(c.normal)},
              {"tangential", f(c.tangential)},
              {"depth_mean", f(c.depth_mean)},
              {"rho_mean_deg", f(c.rho_mean * kRadToDeg)},
              {"alpha_mean_deg", f(c.alpha_mean * kRadToDeg)},
              {"delta_eff_mean_deg", f(c.delta_eff_mean * kRadToDeg)},
              {"slices_active", c.slices_active},
              {"slices_singular", c.slices_singular}};
  double q_mean = 0.0;
  int q_n = 0;
  for (const auto& s : c.slices)
    if (s.active) q_mean += s.Q, ++q_n;
  // The surcharge's total load on the wedges: sum of Q w_s, acting along gravity.
  double q_total = 0.0;
  for (const auto& [idx, q] : surcharge_) q_total += q * scene_.cutting.slice_width;
  const Vec3 g_dir = scene_.gravity.norm() > 0 ? Vec3(scene_.gravity.normalized()) : Vec3(0, 0, -1);
  r["surcharge"] = {{"Q_mean", f(q_n ? q_mean / q_n : 0.0)}, {"force", fv(q_total * g_dir)}};
  if (particles_) {
    const auto& pv = particles_->volumes();
    r["particles"] = {{"count", particles_->count()},
                      {"tool_force", fv(particles_->toolForce())},
                      {"tool_torque", fv(particles_->toolTorque(tool_state_.pose.position))},
                      {"terrain_force", fv(particles_->terrainForce())},
                      {"spawned", pv.spawned},
                      {"merged", pv.merged_count},
                      {"lost", pv.lost_count}};
  } else {
    r["particles"] = {{"count", 0}, {"tool_force", fv(Vec3::Zero())}};
  }
  if (dynamic_) {
    r["dynamics"] = {{"halted", dynamic_->halted()},
                     {"constraint_force", fv(dynamic_->constraintForce())},
                     {"constraint_torque", fv(dynamic_->constraintTorque())},
                     {"resistance_force", fv(resist_force_)}};
  }
  r["volume"] = {{"soil", soil_volume_},
                 {"particles", particle_volume_},
                 {"carried", carried_volume_},
                 {"removed_total", removed_total_},
                 {"removed_step", carve_.removed_volume},
                 {"lost", lost_volume_},
                 {"discarded", particles_ ? 0.0 : removed_total_}};
  r["carve"] = {{"substeps", carve_.substeps},
                {"vertices_visited", carve_.vertices_visited},
                {"vertices_changed", carve_.vertices_changed},
                {"vertices_removed", carve_.removed.size()}};
  if (options_.log_slices || scene_.cutting.log_slices) {
    nlohmann::json sl = nlohmann::json::array();
    for (const auto& s : c.slices) {
      sl.push_back({{"index", s.index},
                    {"centre", fv(s.centre)},
                    {"alpha_deg", f(s.alpha * kRadToDeg)},
                    {"rho_deg", f(s.rho * kRadToDeg)},
                    {"depth", f(s.depth)},
                    {"submerged_length", f(s.submerged_length)},
                    {"beta_deg", f(s.beta * kRadToDeg)},
                    {"delta_eff_deg", f(s.delta_eff * kRadToDeg)},
                    {"Q", f(s.Q)},
                    {"v_bw", f(s.v_bw)},
                    {"force", fv(s.force)},
                    {"application_point", fv(s.application_point)},
                    {"normal", f(s.normal)},
                    {"tangential", f(s.tangential)},
                    {"line", nlohmann::json::array({fv(s.line_a), fv(s.line_b)})},
                    {"samples", s.samples},
                    {"active", s.active},
                    {"singular", s.singular},
                    {"clamped_negative", s.clamped_negative}});
    }
    r["slices"] = std::move(sl);
  }
  if (repairs) r["nonfinite_repaired"] = repairs;
  return r;
}

nlohmann::json Simulation::forcesJson() const {
  nlohmann::json meta = {{"scene", scene_.name},
                         {"dt", scene_.dt},
                         {"steps", step_},
                         {"dx", scene_.grid.dx},
                         {"volume_estimator", scene_.grid.volume == VolumeEstimator::Paper ? "paper" : "centered"},
                         {"initial_soil_volume", initial_volume_},
                         {"initial_tool_carve", initial_carve_volume_},
                         {"units", {{"length", "m"}, {"time", "s"}, {"force", "N"}, {"torque", "N m"},
                                    {"volume", "m^3"}, {"Q", "N/m"}, {"angle", "deg"}}},
                         {"frame", "world, z up; forces and torques act on the tool; torque about the tool origin"}};
  return {{"meta", meta}, {"steps", steps_}};
}

double Simulation::budgetTotal() const {
  // Without particles the removed soil leaves the model: it is counted as "discarded" so
  // the budget still closes on the level set's own measurement. Particles that left the
  // grid are "lost", counted, not dropped.
  return soil_volume_ + particle_volume_ + carried_volume_ + lost_volume_ + (particles_ ? 0.0 : removed_total_);
}

nlohmann::json Simulation::timingsJson() const { return timings_.perStepJson(); }

nlohmann::json Simulation::summaryJson() const {
  const double budget_now = budgetTotal();
  nlohmann::json s;
  s["scene"] = scene_.name;
  s["steps"] = step_;
  s["dt"] = scene_.dt;
  s["dx"] = scene_.grid.dx;
  s["phases"] = timings_.statsJson();
  s["paper_scope_median_ms"] = timings_.medianOfSum({"carve", "overlap", "slope", "fee"});
  s["volume"] = {{"initial", initial_volume_},
                 {"soil", soil_volume_},
                 {"particles", particle_volume_},
                 {"carried", carried_volume_},
                 {"removed_total", removed_total_},
                 {"discarded", particles_ ? 0.0 : removed_total_},
                 {"lost", lost_volume_},
                 {"budget_relative_error", initial_volume_ > 0 ? std::abs(budget_now - initial_volume_) / initial_volume_ : 0.0},
                 {"budget_max_relative_error", max_budget_error_}};
  s["particles"] = {{"peak_count", particle_peak_}};
  s["grid"] = {{"memory_bytes", grid_->memoryBytes()}, {"dense_blocks", grid_->denseBlockCount()}};
  return s;
}

}  // namespace terracut
