#include "sim/simulation.h"

#include <cmath>
#include <string>

#include "core/error.h"
#include "mesh/chunked_mesher.h"
#include "particles/particle_system.h"
#include "particles/surcharge.h"
#include "sim/dynamic_tool.h"
#include "sim/scene_setup.h"
#include "sim/step_record.h"

namespace terracut {

Simulation::Simulation(const Scene& scene, const SimulationOptions& options)
    : scene_(scene), options_(options) {
  step_count_ = static_cast<int>(scene_.stepCount());  // <= kMaxSteps (scene.h), fits an int
  grid_ = std::make_unique<SparseGrid>(scene_.grid.min, scene_.grid.max, scene_.grid.dx);
  {
    const auto terrain = makeTerrain(scene_.terrain, &scene_.grid);
    fillGrid(*grid_, *terrain);
  }
  tool_ = makeTool(scene_.tool.shape);
  if (const MeshShape* mesh = scene_.tool.shape.mesh()) {
    // The loader checks the slice width against plates, boxes and buckets; a mesh's width is
    // its extent along its x axis (a 2e11 m wide box mesh lost half its slices in one step of
    // five).
    const Aabb b = tool_->localBounds();
    checkSliceWidth(scene_, b.hi.x() - b.lo.x(), " (" + mesh->path + " along its x axis)");
  }
  if (scene_.tool.motion.type == MotionType::Dynamic) {
    dynamic_ = std::make_unique<DynamicTool>(scene_.tool.motion, *tool_, scene_.tool.pose.pose(), scene_.gravity);
    const Aabb b = tool_->localBounds();
    tool_reach_ = b.lo.cwiseAbs().cwiseMax(b.hi.cwiseAbs()).norm();
    tool_state_ = dynamic_->state();
  } else {
    motion_ = makeMotion(scene_.tool.motion, scene_.tool.pose.pose());
    tool_state_ = motion_->state(0.0);
  }
  volume_ = std::make_unique<VolumeTracker>(*grid_, scene_.grid.volume);
  budget_ = VolumeBudget(volume_->total(), scene_.particles.enabled);
  lanes_ = std::make_unique<Lanes>(options_.threads);
  if (scene_.cutting.enabled) {
    cutting_model_ = std::make_unique<CuttingModel>(scene_.soil, scene_.cutting, *tool_);
    cutting_model_->setLanes(lanes_.get());
  }
  // Carve the tool's initial placement as step 0 so that a tool that starts buried does
  // not count its own footprint as the first step's cut.
  carve_ = carve(*grid_, *tool_, tool_state_.pose, tool_state_.pose, CarveOptions{scene_.grid.volume});
  initial_carve_volume_ = carve_.removed_volume;
  budget_.addRemoved(carve_.removed_volume);
  budget_.setSoil(volume_->update(*grid_));
  if (options_.need_mesh || scene_.particles.enabled) {
    mesher_ = std::make_unique<ChunkedMesher>();
    mesher_->update(*grid_);
  }
  // A dynamic tool that starts in the soil meets its failure bound from its first step: the
  // FEE of the initial placement, for the motion it attempts (the bounds of later steps
  // come from the step before, cuttingPhase). Without it the first step was free: a plate
  // driven at 0.9 of its bound travelled D^2 dt^2 / (2 m (|F| - D)) before halting, 1.29 m
  // at dt 0.1 s, and one driven at its bound coasted on at D dt / m.
  if (dynamic_ && cutting_model_) {
    const CuttingResult initial = cutting_model_->evaluate(*grid_, carve_, cuttingInput());
    if (initial.slices_active > 0) {
      resist_force_ = initial.force;
      resist_torque_ = initial.torque;
      resist_set_ = true;
    }
  }
  if (scene_.particles.enabled) {
    particles_ = std::make_unique<ParticleSystem>(scene_.particles, scene_.gravity, *grid_, scene_.grid.volume);
    // The tool's initial footprint is soil too: it waits in the reservoirs for a wedge.
    pending_initial_ = carve_.removed_volume;
    surcharge_filter_ = std::make_unique<SurchargeFilter>(scene_.particles.surcharge_tau);
  }
}

Simulation::~Simulation() = default;

void Simulation::step() {
  if (done()) throw Error("simulation: step() after the last step");
  timings_.beginStep();
  const Pose previous = tool_state_.pose;
  // The helper wakes while the tool advances and the soil is carved, so that it is polling
  // when the overlap phase's tool plane fit comes (the step's first parallel part).
  lanes_->prepare();
  carvePhase(advanceTool());
  cuttingPhase(previous);
  meshPhase();
  particlePhase();
  volumePhase();
  ++step_;
  Stopwatch sw;
  last_record_ = stepRecord();
  if (options_.keep_records) steps_.push_back(last_record_);
  timings_.add("log", sw.ms());
}

// The tool's state at the end of the step: the script, or the dynamic body against the
// soil failure bounds of the last step (sim/dynamic_tool.h).
ToolState Simulation::advanceTool() {
  Stopwatch sw;
  ToolState next;
  if (dynamic_) {
    dynamic_->setResistance(resist_force_, resist_torque_);
    if (particles_) {
      dynamic_->setExternalLoad(particles_->toolForce(), particles_->toolTorque(tool_state_.pose.position));
      dynamic_->setCarriedMass(particles_->carriedMass());  // the carried soil moves with the tool
    }
    next = dynamic_->step(scene_.dt);
  } else {
    // The velocity of the sweep this step carves (scene/motion.h, Motion::stepState).
    next = motion_->stepState(step_ * scene_.dt, (step_ + 1) * scene_.dt);
  }
  timings_.add("tool", sw.ms());
  return next;
}

void Simulation::carvePhase(const ToolState& next) {
  Stopwatch sw;
  CarveOptions copt;
  copt.estimator = scene_.grid.volume;
  copt.start_carved = true;  // the constructor's carve, then every step's, ended at this pose
  // Two lanes of block columns on two threads (src/levelset/carve.cpp), split where the slope
  // march split its slices in the last step: each core then marches mostly what it carved.
  copt.lanes = lanes_.get();
  if (cutting_model_) cutting_model_->laneBoundary(copt.split_point, copt.split_normal);
  try {
    carve(*grid_, *tool_, tool_state_.pose, next.pose, copt, carve_);  // reuses carve_'s storage
  } catch (const Error& e) {
    if (!dynamic_) throw;
    // The carve names dt and the tool's walls; a dynamic body's step is set by its keys.
    throw Error(std::string(e.what()) + "; the tool is dynamic (tool.motion.type): its step follows " +
                "tool.motion.drive_force, tool.motion.drive_torque and tool.motion.mass (a light body under a large "
                "drive moves far)");
  }
  tool_state_ = next;
  budget_.addRemoved(carve_.removed_volume);
  timings_.add("carve", sw.ms());
}

CuttingStepInput Simulation::cuttingInput() const {
  CuttingStepInput in;
  in.pose = tool_state_.pose;
  in.velocity = tool_state_.velocity;
  in.angular_velocity = tool_state_.angular_velocity;
  in.gravity = scene_.gravity;
  in.surcharge_profile = surcharge_profiles_.empty() ? nullptr : &surcharge_profiles_;
  in.gate_approach = !dynamic_;  // issue 12: a dynamic tool at rest keeps its resistance
  if (dynamic_) {
    // Issue 12 item 5: the bound of the next step is the FEE of the motion the tool
    // attempts in it (docs/wedge_physics.md "A dynamic tool at rest"). The external load
    // in it is the last one set (the particles' of the previous step: they are stepped
    // after this phase).
    in.attempted = true;
    in.attempted_velocity = dynamic_->attemptedVelocity(scene_.dt);
    in.attempted_angular_velocity = dynamic_->attemptedAngularVelocity(scene_.dt);
  }
  return in;
}

void Simulation::cuttingPhase(const Pose& previous) {
  if (cutting_model_) {
    cutting_ = cutting_model_->evaluate(*grid_, carve_, cuttingInput());
    timings_.add("overlap", cutting_.ms_overlap);
    timings_.add("slope", cutting_.ms_slope);
    timings_.add("fee", cutting_.ms_fee);
  }
  if (!dynamic_) return;
  // Soil failure bounds for the next step (sim/dynamic_tool.h): the FEE of the last step
  // that cut; zero once the tool moves without touching soil; kept while it is halted.
  // "Moved" must be a real move (1e-3 dx, rotations counted at the tool's farthest
  // point): a halted tool still jitters by Bullet's single-precision round-off (~1e-8 m),
  // which changes a handful of vertices by float noise; the overlap analysis then sees a
  // sliver of the wedge (2 of 10 slices) and a fraction of the force, and taking that as
  // the bound let a halted tool lurch forward every other step.
  // Without a bound yet (the run's start, or after moving through air), the first FEE that
  // cuts is taken whatever the move: a tool that starts slowly (a heavy body, a small dt: a
  // 2000 kg plate driven at 0.9 of its bound at dt 1e-4 moved 1.3e-8 m in its first step)
  // otherwise kept the zero bound, and ran free against a drive below the soil's, until its
  // step exceeded 1e-3 dx (3,830 steps, 0.5 m/s).
  const double moved = (tool_state_.pose.position - previous.position).norm() +
                       previous.rotation.angularDistance(tool_state_.pose.rotation) * tool_reach_;
  if (moved > 1e-3 * scene_.grid.dx || !resist_set_) {
    if (cutting_.slices_active > 0) {
      resist_force_ = cutting_.force;
      resist_torque_ = cutting_.torque;
      resist_set_ = true;
    } else {
      resist_force_.setZero();
      resist_torque_.setZero();
      resist_set_ = false;
    }
  }
}

void Simulation::meshPhase() {
  if (!mesher_) return;
  Stopwatch sw;
  mesher_->update(*grid_);
  for (const auto& k : mesher_->changedChunks()) chunk_revision_[k] = ++revision_counter_;
  timings_.add("mesh", sw.ms());
}

void Simulation::particlePhase() {
  if (!particles_) return;
  Stopwatch sw;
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
  updateSurcharge();
  particle_peak_ = std::max(particle_peak_, particles_->count());
  timings_.add("particles", sw.ms());
}

void Simulation::volumePhase() {
  Stopwatch sw;
  budget_.setSoil(volume_->update(*grid_));
  if (particles_) {
    const ParticleVolumes& pv = particles_->volumes();
    budget_.setParticles(pv.particles(), pending_initial_, pv.lost, pv.carried);
  }
  budget_.endStep();
  timings_.add("volume", sw.ms());
}

nlohmann::json Simulation::stepRecord() const {
  StepRecordBuilder rb;
  nlohmann::json r;
  r["step"] = step_;
  r["t"] = step_ * scene_.dt;
  r["tool"] = rb.tool(tool_state_);
  r["fee"] = rb.fee(cutting_);
  r["surcharge"] = rb.surcharge(cutting_, surcharge_, scene_.gravity, particle_weight_);
  if (particles_) {
    const auto& pv = particles_->volumes();
    r["particles"] = {{"count", particles_->count()},
                      {"tool_force", rb.vec(particles_->toolForce())},
                      {"tool_torque", rb.vec(particles_->toolTorque(tool_state_.pose.position))},
                      {"terrain_force", rb.vec(particles_->terrainForce())},
                      {"spawned", pv.spawned},
                      {"merged", pv.merged_count},
                      {"lost", pv.lost_count},
                      {"carried", pv.carried_count},
                      {"released", pv.released_count}};
  } else {
    r["particles"] = {{"count", 0}, {"tool_force", rb.vec(Vec3::Zero())}};
  }
  if (dynamic_) {
    r["dynamics"] = {{"halted", dynamic_->halted()},
                     {"constraint_force", rb.vec(dynamic_->constraintForce())},
                     {"constraint_torque", rb.vec(dynamic_->constraintTorque())},
                     {"resistance_force", rb.vec(resist_force_)},
                     {"mass", dynamic_->mass()}};
  }
  r["volume"] = {{"soil", budget_.soil()},
                 {"particles", budget_.particles()},
                 {"carried", budget_.carried()},
                 {"removed_total", budget_.removedTotal()},
                 {"removed_step", carve_.removed_volume},
                 {"lost", budget_.lost()},
                 {"discarded", budget_.discarded()}};
  r["carve"] = {{"substeps", carve_.substeps},
                {"vertices_visited", carve_.vertices_visited},
                {"vertices_changed", carve_.vertices_changed},
                {"vertices_removed", carve_.removed.size()}};
  if (options_.log_slices || scene_.cutting.log_slices) r["slices"] = rb.slices(cutting_);
  if (rb.repairs()) r["nonfinite_repaired"] = rb.repairs();
  return r;
}

nlohmann::json Simulation::forcesMeta(int steps) const {
  return {{"scene", scene_.name},
          {"dt", scene_.dt},
          {"steps", steps},
          {"dx", scene_.grid.dx},
          {"volume_estimator", scene_.grid.volume == VolumeEstimator::Paper ? "paper" : "centered"},
          {"initial_soil_volume", budget_.initial()},
          {"initial_tool_carve", initial_carve_volume_},
          {"units", {{"length", "m"}, {"time", "s"}, {"force", "N"}, {"torque", "N m"},
                     {"volume", "m^3"}, {"Q", "N/m"}, {"angle", "deg"}}},
          {"frame", "world, z up; forces and torques act on the tool; torque about the tool origin"}};
}

nlohmann::json Simulation::forcesJson() const {
  if (!options_.keep_records) throw Error("Simulation::forcesJson: the records were streamed (keep_records is off)");
  return {{"meta", forcesMeta(step_)}, {"steps", steps_}};
}

nlohmann::json Simulation::timingsJson() const { return timings_.perStepJson(); }

// Issue 12 (docs/wedge_physics.md): the particles' vertical load binned along each slice's
// slope line, filtered (impulse-conserving exponential average, particles.surcharge_tau),
// each bin's load bounded below by 0 and each slice's total above by the weight of the
// particles in the column above the footprint; the next
// step's FEE carries Q(beta) = the part within each trial wedge's length.
void Simulation::updateSurcharge() {
  const double ws = scene_.cutting.slice_width, reach = scene_.cutting.slope_march;
  const double bin = std::max(scene_.particles.radius, reach / kMaxSurchargeBins);
  const std::map<int, SurchargeProfile> raw =
      terracut::surchargeProfiles(particles_->terrainContacts(), cutting_.slices, ws, scene_.gravity, reach, bin);
  surcharge_profiles_ = surcharge_filter_->update(raw, scene_.dt);
  boundBelowByZero(&surcharge_profiles_);  // particles press on the wedge, they do not pull it
  std::vector<Vec3> centres;
  for (const ParticleState& p : particles_->particles()) centres.push_back(p.position);
  const double w_particle = scene_.particles.density * particles_->particleVolume() * scene_.gravity.norm();
  particle_weight_ = w_particle * double(centres.size());
  boundByColumnWeight(&surcharge_profiles_,
                      columnWeightPerSlice(centres, w_particle, cutting_.slices, ws, scene_.gravity, reach));
  surcharge_.clear();
  for (const auto& [index, p] : surcharge_profiles_) surcharge_[index] = p.total();
}

nlohmann::json Simulation::summaryJson() const {
  nlohmann::json s;
  s["scene"] = scene_.name;
  s["steps"] = step_;
  s["dt"] = scene_.dt;
  s["dx"] = scene_.grid.dx;
  s["phases"] = timings_.statsJson();
  s["paper_scope_median_ms"] = timings_.medianOfSum({"carve", "overlap", "slope", "fee"});
  s["volume"] = {{"initial", budget_.initial()},
                 {"soil", budget_.soil()},
                 {"particles", budget_.particles()},
                 {"carried", budget_.carried()},
                 {"removed_total", budget_.removedTotal()},
                 {"discarded", budget_.discarded()},
                 {"lost", budget_.lost()},
                 {"budget_relative_error", budget_.relativeError()},
                 {"budget_max_relative_error", budget_.maxRelativeError()}};
  s["particles"] = {{"peak_count", particle_peak_}};
  // Issue 12: particles.density defaults to soil.gamma / |g|; a scene that sets them apart
  // gets both (and the particles' specific weight) in the summary.
  const double gamma_particles = scene_.particles.density * scene_.gravity.norm();
  if (std::abs(gamma_particles - scene_.soil.gamma) > 1e-9 * std::max(1.0, scene_.soil.gamma)) {
    s["particles"]["density"] = scene_.particles.density;
    s["particles"]["specific_weight"] = gamma_particles;
    s["particles"]["soil_gamma"] = scene_.soil.gamma;
  }
  s["grid"] = {{"memory_bytes", grid_->memoryBytes()}, {"dense_blocks", grid_->denseBlockCount()}};
  return s;
}

}  // namespace terracut
