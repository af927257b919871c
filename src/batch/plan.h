// Batch plans (docs/batch.md): a base scene plus the runs to make of it, an
// explicit list of `--set`-style overrides and/or a product of axes, validated as strictly
// as scenes before anything runs.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace terracut::batch {

/// A malformed plan (unknown key, wrong type): the whole plan is refused.
class PlanError : public Error {
 public:
  explicit PlanError(const std::string& what) : Error(what) {}
};

/// Largest slurm.max_parallel (--max-parallel) and --max-array-size: Slurm's MaxArraySize may
/// not exceed 4,000,001 (slurm.conf(5)), so no array has more tasks, and a larger limit on the
/// tasks running at once would limit nothing.
inline constexpr int kMaxSlurmArray = 4000001;

/// Slurm settings of a plan ("slurm": {...}); flags of the command override them.
struct SlurmSettings {
  std::string time = "01:00:00";          ///< --time of every array task [HH:MM:SS]
  std::string mem = "2G";                 ///< --mem of every array task
  int max_parallel = 0;                   ///< K in --array=0-(n-1)%K; 0: no limit; <= kMaxSlurmArray
  std::string partition;                  ///< --partition (empty: the cluster's default)
  std::vector<std::string> extra;         ///< further "#SBATCH ..." lines, passed through
};

/// One run of a plan, resolved.
struct RunSpec {
  int index = 0;                  ///< position in the plan's run list
  std::string id;                 ///< stable id (runId of the overrides)
  nlohmann::json overrides;       ///< flat object {"key.path": value}, `set` merged in
  int repeat = 0;                 ///< 0 .. repeats-1
  bool valid = true;              ///< the scene resolved and validated with these overrides
  std::string error;              ///< when !valid: "run <id>: <key>: <message>"
  std::string scene_hash;         ///< hash of the resolved scene (valid runs)
  bool reference_only = false;    ///< added by a study's {"reference": {"run": ...}}
};

/// Most runs a plan may expand to (product x runs, times repeats, plus a study's reference):
/// a typo in an axis (a range written out to millions of values) is refused at once instead
/// of validating millions of scenes (docs/batch.md, "Plans").
inline constexpr double kMaxPlanRuns = 100000;

struct Plan {
  std::filesystem::path path;     ///< the plan file (absolute)
  nlohmann::json document;        ///< the plan as read
  std::filesystem::path scene;    ///< base scene (absolute; relative to the plan file in JSON)
  nlohmann::json set = nlohmann::json::object();
  int repeats = 1;
  bool render = false;
  double timeout_s = 0.0;         ///< per-run wall-clock limit [s]; 0: none
  SlurmSettings slurm;
  nlohmann::json reference;       ///< study only (null in a batch)
  std::vector<std::string> metrics;  ///< study only
  std::vector<RunSpec> runs;

  /// Command-line arguments (after the binary) of `terracut run` for one run.
  std::vector<std::string> runArgs(const RunSpec& run, const std::filesystem::path& out) const;
};

/// Metrics a study may judge (see study.h).
const std::vector<std::string>& knownMetrics();

/// Parse and expand a plan document; `path` is where it came from (relative scene paths are
/// resolved from its folder). With `validate_scenes`, every run's scene is loaded with its
/// overrides: runs whose overrides are invalid are marked invalid with the error, the rest get
/// their scene hash. Throws PlanError for a malformed plan.
Plan parsePlan(const nlohmann::json& doc, const std::filesystem::path& path, bool validate_scenes = true);
/// Read and parse a plan file (PlanError when unreadable or not JSON).
Plan loadPlan(const std::filesystem::path& path, bool validate_scenes = true);

/// "key=<JSON value>" for `terracut run --set`.
std::string setArgument(const std::string& key, const nlohmann::json& value);

}  // namespace terracut::batch
