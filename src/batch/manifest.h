// The batch folder (docs/batch.md):
//   DIR/batch.json            the expanded plan: every run's id, overrides, validity, scene hash
//   DIR/runs/<id>/            `terracut run` outputs, run.log, batch_run.json (the run's record)
//   DIR/manifest.json, .csv   built from the records of whatever has finished (collect)
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "batch/plan.h"

namespace terracut::batch {

/// What one finished (or failed) run left behind: DIR/runs/<id>/batch_run.json.
struct RunRecord {
  std::string id;
  std::string status;        ///< "ok" | "failed" | "timeout"
  int exit_code = 0;
  std::string error;         ///< first error line of the run's log (empty when ok)
  double wall_s = 0;         ///< wall time [s]
  double peak_rss_mb = 0;    ///< peak resident memory of the run [MiB]
  std::string scene_hash;    ///< resolved scene the outputs belong to
  std::string binary_hash;   ///< terracut binary that made them
  bool render = false;       ///< run with frames (the plan's `render`; not part of the resolved scene)
  nlohmann::json slurm;      ///< {"job_id", "task_id"} under Slurm, else null
};

nlohmann::json toJson(const RunRecord& r);
RunRecord recordFromJson(const nlohmann::json& j);

std::filesystem::path runDir(const std::filesystem::path& dir, const std::string& id);
std::filesystem::path recordPath(const std::filesystem::path& dir, const std::string& id);
std::optional<RunRecord> readRecord(const std::filesystem::path& dir, const std::string& id);
void writeRecord(const std::filesystem::path& dir, const RunRecord& r);

/// The expanded plan written to DIR/batch.json (binary path and hash included).
nlohmann::json batchJson(const Plan& plan, const std::filesystem::path& binary, const std::string& binary_hash);
/// Write DIR/batch.json atomically.
void writeBatchJson(const std::filesystem::path& dir, const nlohmann::json& batch);
nlohmann::json readBatchJson(const std::filesystem::path& dir);

/// A run's outputs are complete for this scene, binary and `render` (the plan's; what --resume
/// skips). A record without "render" (older batches) reads as false, the plan's default.
bool runComplete(const std::filesystem::path& dir, const std::string& id, const std::string& scene_hash,
                 const std::string& binary_hash, bool render);

/// Key metrics of a finished run folder: paper_scope_ms_per_step, total_ms_per_step,
/// normal_peak [N], volume_budget_error (relative), steps.
nlohmann::json runMetrics(const std::filesystem::path& run_dir);

/// Build the manifest of DIR from batch.json and the run records ("pending" for runs with
/// no record yet), write manifest.json and manifest.csv, and return it.
nlohmann::json collect(const std::filesystem::path& dir);
/// The two halves of collect: the manifest, and its two files (OutputError when the file
/// system does not take them: a read-only archive of a batch, a full disk).
nlohmann::json buildManifest(const std::filesystem::path& dir);
void writeManifest(const std::filesystem::path& dir, const nlohmann::json& manifest);

/// Text file written atomically (temporary name, then rename).
void writeTextAtomic(const std::filesystem::path& path, const std::string& text);
nlohmann::json readJsonFile(const std::filesystem::path& path);

}  // namespace terracut::batch
