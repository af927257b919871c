// terracut batch PLAN.json --out DIR [--jobs N] [--resume] [--timeout S] [--slurm ...]
// terracut batch collect DIR
// terracut batch task DIR --task T           (the body of one Slurm array task)
// Thin command over src/batch/: plan validation, the local pool, the Slurm array and the
// manifest (docs/batch.md).
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "app/cli_support.h"
#include "app/commands.h"
#include "app/output_dir.h"
#include "batch/manifest.h"
#include "batch/plan.h"
#include "batch/pool.h"
#include "batch/slurm.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terracut::app {

namespace {

struct BatchArgs {
  std::string plan, out, collect_dir, task_dir;
  int jobs = 1, task = -1, max_parallel = -1, max_array_size = 0;
  bool resume = false, quiet = false, slurm = false, wait = false, dry_run = false;
  bool out_given = false;  ///< --out on the command line (`--out ""` is given, and empty)
  double timeout_s = 0.0;
  std::string time, mem, partition;
  std::vector<std::string> sbatch_lines;
};

/// A batch folder named on the command line (collect, task): absolute; an empty path is bad
/// usage (fs::absolute of it threw a raw filesystem error, exit 1).
fs::path batchFolderArgument(const std::string& text, const char* command) {
  if (text.empty()) throw batch::PlanError(std::string(command) + ": the folder DIR is an empty path; give a batch folder");
  return fs::absolute(text);
}

/// Count of runs by status in a manifest.
void tally(const json& manifest, int& ok, int& failed, int& timeout, int& pending) {
  ok = failed = timeout = pending = 0;
  for (const auto& r : manifest["runs"]) {
    const std::string s = r["status"];
    if (s == "ok") ++ok;
    else if (s == "timeout") ++timeout;
    else if (s == "pending") ++pending;
    else ++failed;
  }
}

int report(const json& manifest, const fs::path& dir, bool quiet, bool written = true) {
  int ok, failed, timeout, pending;
  tally(manifest, ok, failed, timeout, pending);
  if (!quiet) {
    for (const auto& r : manifest["runs"])
      if (r["status"] == "failed" || r["status"] == "timeout")
        std::fprintf(stderr, "batch: run %s %s: %s\n", r["id"].get<std::string>().c_str(),
                     r["status"].get<std::string>().c_str(), r["error"].get<std::string>().c_str());
    std::fprintf(stderr, "batch: %d ok, %d failed, %d timed out, %d not run; manifest %s%s\n", ok, failed, timeout,
                 pending, (dir / "manifest.json").string().c_str(), written ? "" : " not written");
  }
  return failed + timeout + pending > 0 ? 1 : 0;
}

int runBatch(const BatchArgs& a) {
  if (a.plan.empty()) throw CLI::CallForHelp();
  if (!a.out_given) throw CLI::RequiredError("--out");
  // The Slurm options without --slurm: refused before the folder is made (nothing written).
  if (!a.slurm) {
    const std::pair<bool, const char*> slurm_only[] = {
        {a.wait, "--wait"}, {a.dry_run, "--dry-run"}, {!a.time.empty(), "--time"}, {!a.mem.empty(), "--mem"},
        {!a.partition.empty(), "--partition"}, {a.max_parallel >= 0, "--max-parallel"},
        {!a.sbatch_lines.empty(), "--sbatch"}, {a.max_array_size > 0, "--max-array-size"}};
    for (const auto& [given, name] : slurm_only)
      if (given) throw CLI::ValidationError(name, "only with --slurm");
  }
  // Values that go into the sbatch script: a control character (a line break) would add a
  // line of its own there, a command run on the node (and sbatch ignores the #SBATCH lines
  // after it).
  for (const auto& [value, name] : {std::pair<const std::string*, const char*>{&a.time, "--time"},
                                    {&a.mem, "--mem"}, {&a.partition, "--partition"}})
    if (const std::string why = batch::controlCharacterProblem(*value); !why.empty())
      throw CLI::ValidationError(name, batch::quoted(*value) + " " + why);
  for (const auto& l : a.sbatch_lines)
    if (const std::string why = batch::controlCharacterProblem(l); !why.empty())
      throw CLI::ValidationError("--sbatch", batch::quoted(l) + " " + why);
  // Before the plan is read (a file, an empty path: exit 2, nothing written).
  const fs::path dir = batch::checkOutFolder(a.out);
  const batch::Plan plan = batch::loadPlan(a.plan);
  for (const auto& r : plan.runs)
    if (!r.valid && !a.quiet) std::fprintf(stderr, "batch: invalid run: %s\n", r.error.c_str());
  if (a.slurm) {
    // Checked before the folder is made: sbatch's #SBATCH --output cannot name every folder.
    if (const std::string why = batch::sbatchPathProblem((dir / "slurm").string()); !why.empty())
      throw CLI::ValidationError("--out", "with --slurm: the folder " + dir.string() + " " + why);
  }
  const batch::FolderLock lock(dir);  // before batch.json: one batch or study in DIR at a time
  const json bj = batch::prepareBatch(plan, dir);
  if (a.slurm) {
    batch::SlurmOptions so;
    so.settings = plan.slurm;
    if (!a.time.empty()) so.settings.time = a.time;
    if (!a.mem.empty()) so.settings.mem = a.mem;
    if (!a.partition.empty()) so.settings.partition = a.partition;
    if (a.max_parallel >= 0) so.settings.max_parallel = a.max_parallel;
    for (const auto& l : a.sbatch_lines) so.settings.extra.push_back(l);
    bool from_cluster = false;
    so.max_array_size = a.max_array_size > 0 ? a.max_array_size : batch::queryMaxArraySize(&from_cluster);
    so.resume = a.resume;
    so.timeout_s = a.timeout_s > 0 ? a.timeout_s : plan.timeout_s;
    batch::ArrayLayout layout;
    const fs::path script = batch::writeSbatch(dir, bj, so, &layout);
    if (!a.quiet)
      std::fprintf(stderr, "batch: %d runs as %d array tasks (%d per task; MaxArraySize %d%s): %s\n", layout.runs,
                   layout.tasks, layout.runs_per_task, so.max_array_size,
                   a.max_array_size > 0 ? ", from --max-array-size" : from_cluster ? ", from scontrol" : ", default",
                   script.string().c_str());
    if (a.dry_run) {
      batch::collect(dir);  // every valid run "pending", invalid ones failed
      return 0;
    }
    const std::string job = batch::submit(script, a.wait);
    if (!a.quiet) std::fprintf(stderr, "batch: submitted job %s%s\n", job.c_str(), a.wait ? ", waiting" : "");
    writeFileAtomic(dir / "slurm" / "job_id", job + "\n");
    const json manifest = batch::collect(dir);
    if (!a.wait) return 0;
    return report(manifest, dir, a.quiet);
  }
  batch::PoolOptions po;
  po.jobs = a.jobs;
  po.resume = a.resume;
  po.timeout_s = a.timeout_s;
  po.progress = !a.quiet;
  const batch::PoolResult r = batch::runLocal(dir, po);
  const json manifest = batch::readJsonFile(dir / "manifest.json");
  if (r.stopped) {
    std::fprintf(stderr, "batch: stopped by a signal; %d runs not done (rerun with --resume)\n", r.not_run);
    return 130;
  }
  return report(manifest, dir, a.quiet);
}

}  // namespace

void addBatchCommand(CLI::App& root, int& exit_code) {
  auto args = std::make_shared<BatchArgs>();
  CLI::App* cmd = root.add_subcommand("batch", "run a plan of scene variants on a local pool or a Slurm array");
  cmd->footer(
      "Writes DIR/batch.json, DIR/runs/<id>/ (the run outputs, run.log, batch_run.json) and\n"
      "DIR/manifest.json + manifest.csv; DIR must be new, empty or an earlier batch's folder. Exit code:\n"
      "0 every run ok, 1 a run failed or timed out, 2 a malformed plan, an --out refused, a DIR that is\n"
      "not a batch folder (collect, task) or bad usage, 130 stopped by SIGINT/SIGTERM/SIGHUP.\n"
      "Plans, the folder, the local pool and Slurm: docs/batch.md.");
  cmd->add_option("plan", args->plan, "plan file (JSON)");
  cmd->add_option("--out", args->out, "output folder: new, empty, or an earlier batch's or study's (rerun there; --resume)");
  cmd->add_option("--jobs,-j", args->jobs, "worker processes of the local pool")->check(integerIn(1, 1024));
  cmd->add_flag("--resume", args->resume, "skip runs complete for the same resolved scene and binary");
  // Checked as the plan's timeout_s is (a finite number >= 0): CLI11's own parse took -5, nan
  // and inf, and a negative or NaN limit was silently no limit.
  const NumberRange timeout_range{0.0, 1e12};
  addNumber(*cmd, "--timeout", args->timeout_s, "per-run wall-clock limit [s] (0: the plan's timeout_s)",
            timeout_range);
  cmd->add_flag("--quiet,-q", args->quiet, "no progress line");
  cmd->add_flag("--slurm", args->slurm, "submit as a Slurm job array instead of the local pool");
  cmd->add_flag("--wait", args->wait, "with --slurm: follow the job to its end, then collect");
  cmd->add_flag("--dry-run", args->dry_run, "with --slurm: only write DIR/slurm/batch.sbatch");
  cmd->add_option("--time", args->time, "with --slurm: --time of each task (default: plan slurm.time, 01:00:00)");
  cmd->add_option("--mem", args->mem, "with --slurm: --mem of each task (default: plan slurm.mem, 2G)");
  cmd->add_option("--partition", args->partition, "with --slurm: partition");
  // Ranges checked by CLI11 (exit 2): a negative --max-parallel used to be ignored without a word.
  cmd->add_option("--max-parallel", args->max_parallel, "with --slurm: K in --array=0-(n-1)%K (0: no limit)")
      ->check(integerIn(0, batch::kMaxSlurmArray));
  cmd->add_option("--sbatch", args->sbatch_lines, "with --slurm: extra #SBATCH line (repeatable)")->allow_extra_args(false);
  cmd->add_option("--max-array-size", args->max_array_size,
                  "with --slurm: the cluster's MaxArraySize (default: scontrol show config, else 1001)")
      ->check(integerIn(1, batch::kMaxSlurmArray));

  CLI::App* col = cmd->add_subcommand("collect", "build DIR/manifest.json and .csv from whatever has finished");
  col->add_option("dir", args->collect_dir, "batch folder")->required();
  CLI::App* task = cmd->add_subcommand("task", "run one Slurm array task of DIR (used by batch.sbatch)");
  task->add_option("dir", args->task_dir, "batch folder")->required();
  task->add_option("--task", args->task, "array task index")->required();
  task->add_flag("--resume", args->resume, "skip complete runs");
  addNumber(*task, "--timeout", args->timeout_s, "per-run wall-clock limit [s] (0: none)", timeout_range);

  cmd->callback([cmd, col, task, args, &exit_code]() {
    try {
      if (col->parsed()) {
        const fs::path dir = batchFolderArgument(args->collect_dir, "batch collect");
        // The state first: a folder where the manifest cannot be written (a read-only archive
        // of a batch) printed only the write's error, nothing of its runs.
        const json manifest = batch::buildManifest(dir);
        try {
          batch::writeManifest(dir, manifest);
        } catch (const std::exception&) {
          (void)report(manifest, dir, false, false);
          throw;  // exit 1, naming the file and the OS's reason
        }
        exit_code = report(manifest, dir, false);
      } else if (task->parsed()) {
        const batch::TaskResult r =
            batch::runTask(batchFolderArgument(args->task_dir, "batch task"), args->task, args->resume, args->timeout_s);
        if (r.stopped) std::fprintf(stderr, "batch task: stopped by a signal; its runs not done have no record (rerun with --resume)\n");
        exit_code = r.stopped ? 130 : r.bad ? 1 : 0;
      } else {
        if (args->plan.empty()) {  // `terracut batch` alone: the usage (runBatch names a missing --out)
          std::fprintf(stderr, "%s", cmd->help().c_str());
          exit_code = 2;
          return;
        }
        args->out_given = cmd->count("--out") > 0;
        exit_code = runBatch(*args);
      }
    } catch (const CLI::Error&) {
      throw;
    } catch (const batch::PlanError& e) {
      std::fprintf(stderr, "terracut batch: error: %s\n", e.what());
      exit_code = 2;
    } catch (const std::exception& e) {  // sbatch, the file system, a broken batch folder
      std::fprintf(stderr, "terracut batch: error: %s\n", e.what());
      exit_code = 1;
    }
  });
}

}  // namespace terracut::app
