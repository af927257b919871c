// The step loop of docs/model.md section 2: tool pose, carving, overlap analysis and slicing, slope
// estimation, FEE, particles, meshing. Each step builds its record (sim/step_record.h) and
// closes the volume budget (sim/volume_budget.h); the command streams the records to
// forces.json (sim/step_log.h). Rendering is not here (the core library has no OpenGL): the
// command asks for the state it needs after each step.
#pragma once

#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "cutting/cutting_model.h"
#include "levelset/carve.h"
#include "levelset/sparse_grid.h"
#include "levelset/terrain.h"
#include "levelset/tool_shape.h"
#include "levelset/volume_tracker.h"
#include "mesh/chunked_mesher.h"
#include "particles/surcharge.h"
#include "scene/motion.h"
#include "scene/scene.h"
#include "sim/timing.h"
#include "sim/volume_budget.h"

namespace terracut {

class ParticleSystem;
class DynamicTool;

struct SimulationOptions {
  bool log_slices = false;   ///< per-slice records in every step (also scene cutting.log_slices)
  bool need_mesh = false;    ///< keep the marching-cubes mesh up to date (rendering)
  /// Keep every step record for forcesJson(). The command streams lastRecord() instead
  /// (sim/step_log.h), so that memory does not grow with the step count.
  bool keep_records = true;
  /// Threads for the step's parallel parts: 1 or 2 (core/lanes.h). Results do not depend on it.
  int threads = 1;
};

class Simulation {
 public:
  explicit Simulation(const Scene& scene, const SimulationOptions& options = {});
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  bool done() const { return step_ >= step_count_; }
  /// Advance one time step dt (docs/model.md section 2) and append its record to the log.
  void step();

  int stepIndex() const { return step_; }     ///< steps taken
  int stepCount() const { return step_count_; }
  double time() const { return step_ * scene_.dt; }  ///< [s]
  const Scene& scene() const { return scene_; }
  const SparseGrid& grid() const { return *grid_; }
  const ToolShape& tool() const { return *tool_; }
  const ToolState& toolState() const { return tool_state_; }
  const CuttingResult& cutting() const { return cutting_; }
  const CarveResult& lastCarve() const { return carve_; }
  /// The marching-cubes mesh (null unless options.need_mesh or particles are on).
  ChunkedMesher* mesher() { return mesher_.get(); }
  /// Revision of a chunk's mesh: bumped whenever the mesher rebuilt it (render caches).
  uint64_t chunkRevision(const ChunkKey& key) const {
    auto it = chunk_revision_.find(key);
    return it == chunk_revision_.end() ? 0 : it->second;
  }
  /// The dynamic tool (null unless the motion type is MotionType::Dynamic).
  const DynamicTool* dynamicTool() const { return dynamic_.get(); }
  /// The particle world (null unless particles.enabled).
  const ParticleSystem* particles() const { return particles_.get(); }
  /// The surcharge load along L per slice index that the next step's FEE will carry
  /// (filtered and bounded; docs/wedge_physics.md). Empty without particles.
  const std::map<int, SurchargeProfile>& surchargeProfiles() const { return surcharge_profiles_; }

  /// forces.json document (docs/model.md section 9); no wall-clock figures. Needs keep_records.
  nlohmann::json forcesJson() const;
  /// forces.json "meta" for a log of `steps` steps.
  nlohmann::json forcesMeta(int steps) const;
  /// The record of the last step (forces.json "steps" element).
  const nlohmann::json& lastRecord() const { return last_record_; }
  const VolumeBudget& budget() const { return budget_; }
  /// timings.json: per-step wall times of each phase [ms].
  nlohmann::json timingsJson() const;
  /// summary.json: wall time per phase (median and max per step), step count, volume budget.
  nlohmann::json summaryJson() const;

  /// Record wall time spent outside the core (rendering, writing) for this step [ms].
  void addExternalTime(const char* phase, double ms) { timings_.add(phase, ms); }

  double initialVolume() const { return budget_.initial(); }        ///< [m^3]
  double maxBudgetError() const { return budget_.maxRelativeError(); }  ///< relative

 private:
  // The phases of step(), in order.
  ToolState advanceTool();
  void carvePhase(const ToolState& next);
  CuttingStepInput cuttingInput() const;  ///< the cutting model's input at the present tool state
  void cuttingPhase(const Pose& previous);
  void meshPhase();
  void particlePhase();
  void volumePhase();
  nlohmann::json stepRecord() const;

  Scene scene_;
  SimulationOptions options_;
  int step_ = 0;
  int step_count_ = 0;
  std::unique_ptr<SparseGrid> grid_;
  std::unique_ptr<ToolShape> tool_;
  std::unique_ptr<Motion> motion_;
  std::unique_ptr<DynamicTool> dynamic_;     ///< motion type "dynamic" (docs/model.md section 8)
  Vec3 resist_force_ = Vec3::Zero();          ///< soil failure bound for the next step [N]
  Vec3 resist_torque_ = Vec3::Zero();         ///< [N m] about the tool origin
  bool resist_set_ = false;                   ///< the bound is the FEE of a step that cut (else zero)
  double tool_reach_ = 0.0;                   ///< farthest tool point from its origin [m]
  std::unique_ptr<VolumeTracker> volume_;
  std::unique_ptr<Lanes> lanes_;              ///< options.threads (before the models that use it)
  std::unique_ptr<CuttingModel> cutting_model_;
  std::unique_ptr<ChunkedMesher> mesher_;
  std::unique_ptr<ParticleSystem> particles_;
  ToolState tool_state_;
  CarveResult carve_;
  CuttingResult cutting_;
  std::map<ChunkKey, uint64_t> chunk_revision_;
  uint64_t revision_counter_ = 0;
  std::map<int, double> surcharge_;     ///< load lying on each slice's footprint for the next step, per width [N/m]
  std::map<int, SurchargeProfile> surcharge_profiles_;  ///< that load along L (filtered, bounded), for Q(beta)
  std::unique_ptr<SurchargeFilter> surcharge_filter_;   ///< particles.surcharge_tau
  double particle_weight_ = 0.0;        ///< weight of all live particles after the step [N]
  void updateSurcharge();               ///< issue 12: profiles, filter, column-weight bound
  double initial_carve_volume_ = 0.0;   ///< soil under the tool at t = 0 [m^3]
  double pending_initial_ = 0.0;        ///< initial tool footprint not yet deposited [m^3]
  VolumeBudget budget_{0.0, false};
  int particle_peak_ = 0;
  PhaseTimings timings_;
  nlohmann::json last_record_;
  nlohmann::json steps_ = nlohmann::json::array();  ///< only with options.keep_records
};

}  // namespace terracut
