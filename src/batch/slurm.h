// A batch as a Slurm job array (docs/batch.md): DIR/slurm/batch.sbatch runs
// `terracut batch task DIR --task $SLURM_ARRAY_TASK_ID`, each task one run (or several when
// the plan is larger than the cluster's MaxArraySize); the manifest is collected from the
// run records on the shared folder, not from sacct.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "batch/plan.h"

namespace terracut::batch {

/// MaxArraySize when `scontrol show config` cannot be read (Slurm's own default).
constexpr int kDefaultMaxArraySize = 1001;

/// Parse "MaxArraySize = N" out of `scontrol show config` text; 0 when absent.
int parseMaxArraySize(const std::string& scontrol_text);
/// Ask the cluster (`scontrol show config`); kDefaultMaxArraySize when not reachable.
int queryMaxArraySize(bool* from_cluster = nullptr);

/// How n runs map onto array tasks.
struct ArrayLayout {
  int runs = 0;            ///< runs in the plan (all, valid or not; invalid ones are skipped)
  int tasks = 0;           ///< array tasks: indices 0 .. tasks-1, tasks <= max_array_size
  int runs_per_task = 1;   ///< task t runs [t*runs_per_task, min(runs, (t+1)*runs_per_task))
};
ArrayLayout arrayLayout(int runs, int max_array_size);

struct SlurmOptions {
  SlurmSettings settings;                ///< from the plan, flags applied over it
  int max_array_size = kDefaultMaxArraySize;
  bool resume = false;                   ///< tasks skip runs complete for the same scene and binary
  double timeout_s = 0.0;                ///< per-run limit inside a task [s]; 0: none
};

/// "" when `text` can go into the sbatch script as it is, else what is wrong: a control
/// character (bytes 0x00-0x1F and 0x7F; a line break ends the #SBATCH line and starts a script
/// line that runs on the node, after which sbatch ignores every later #SBATCH line), named
/// with its position, e.g. "holds a line break (\n) at character 9".
std::string controlCharacterProblem(const std::string& text);
/// `text` as a JSON string (quotes around it, control characters escaped): a value named in a
/// message without its line breaks.
std::string quoted(const std::string& text);

/// A path as sbatch's #SBATCH directives read it, for a file name pattern: `%` doubled (a
/// literal percent: %j, %A and the like are Slurm's replacements) and `"` escaped with a
/// backslash, to go inside double quotes (where sbatch keeps spaces and single quotes). Throws
/// Error for a path sbatch cannot be given so: a backslash (it turns the replacements off) or a
/// control character (a line break ends the directive). sbatchPathProblem() says which, or ""
/// when it can.
std::string sbatchPatternText(const std::string& path);
std::string sbatchPathProblem(const std::string& path);

/// The sbatch script text. Throws Error naming the setting when a value of `opt.settings` (time,
/// mem, partition, an extra line) or a path holds a control character (the commands refuse them
/// before, with exit code 2: plan.slurm.* in parsePlan, the flags in terracut batch).
std::string sbatchScript(const std::filesystem::path& dir, const std::filesystem::path& binary,
                         const ArrayLayout& layout, const SlurmOptions& opt);
/// Write DIR/slurm/batch.sbatch (and slurm/layout.json); returns the script path.
std::filesystem::path writeSbatch(const std::filesystem::path& dir, const nlohmann::json& batch,
                                  const SlurmOptions& opt, ArrayLayout* layout_out = nullptr);

/// The job id in `sbatch --parsable` output: the first line that is digits, optionally followed
/// by ";cluster" (sbatch may print warning lines before it); "" when there is none.
std::string parseSubmitJobId(const std::string& sbatch_output);
/// `sbatch --parsable [--wait] script`: returns the job id. Throws Error when sbatch fails;
/// with wait, a non-zero sbatch exit after submission (a task failed) is not an error here:
/// the run records say which runs failed.
std::string submit(const std::filesystem::path& script, bool wait);

/// The Slurm job of an earlier `batch --slurm` in `dir` (DIR/slurm/job_id) when squeue still
/// lists tasks of it (pending, running, suspended, completing or configuring); "" when there is
/// no such record, no squeue, or squeue does not list the job (ended, or unknown to it). A
/// batch or study on that DIR then would rewrite batch.json under the array's tasks, which take
/// no lock of their own (they run on other nodes, later): FolderLock refuses it.
std::string activeSlurmJob(const std::filesystem::path& dir);

struct TaskResult {
  int bad = 0;           ///< runs that did not end ok, invalid runs (not run) included
  bool stopped = false;  ///< SIGINT/SIGTERM arrived: the running run was stopped, none started after
};
/// Body of one array task: run its runs one after the other (records carry the job ids).
/// SIGINT/SIGTERM stop it: the running run gets SIGTERM and no record (docs/batch.md).
/// Throws PlanError (exit code 2) for a folder without slurm/layout.json (not prepared with
/// --slurm) and a task index outside the array.
TaskResult runTask(const std::filesystem::path& dir, int task, bool resume, double timeout_s);

}  // namespace terracut::batch
