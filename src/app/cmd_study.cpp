// terracut study PLAN.json --out DIR [--jobs N] [--resume] [--no-figures]
// A batch (src/batch/pool.h) whose report is speed against error (src/batch/study.h):
// study.json, study.csv, study.md, pareto.png and convergence.png (docs/batch.md, study
// section).
#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <unordered_map>

#include <CLI/CLI.hpp>

#include "app/cli_support.h"
#include "app/commands.h"
#include "batch/manifest.h"
#include "batch/plan.h"
#include "batch/pool.h"
#include "batch/study.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terracut::app {

namespace {
struct StudyArgs {
  std::string plan, out;
  int jobs = 1;
  bool resume = false, quiet = false, no_figures = false, report_only = false;
};

/// --report-only judges the runs of DIR's batch.json: the plan's runs that DIR lacks, or holds
/// for another resolved scene (its base scene, `set` or a default changed since), are named on
/// stderr and counted (exit 1), since the study leaves them out or judges them as they are.
/// They were left out without a word until 2026-12-25. Returns the count.
int reportOnlyMissing(const batch::Plan& plan, const fs::path& dir) {
  const json batch = batch::readBatchJson(dir);  // not a batch folder: exit 2, as buildStudy
  std::unordered_map<std::string, std::string> hashes;  // DIR's run id -> its scene hash
  for (const auto& br : batch["runs"]) hashes[br.value("id", "")] = br.value("scene_hash", "");
  int missing = 0;
  for (const auto& r : plan.runs) {
    if (!r.valid) continue;  // named by the plan's own check as invalid
    const auto it = hashes.find(r.id);
    if (it == hashes.end()) {
      std::fprintf(stderr, "study: plan run %s %s is not in %s/batch.json (never run there): left out of the study\n",
                   r.id.c_str(), r.overrides.dump().c_str(), dir.string().c_str());
      ++missing;
    } else if (it->second != r.scene_hash) {
      std::fprintf(stderr,
                   "study: plan run %s %s: the run in %s was made from another resolved scene (the base scene, `set` "
                   "or a default changed since): judged as it is; rerun the study with --resume to redo it\n",
                   r.id.c_str(), r.overrides.dump().c_str(), dir.string().c_str());
      ++missing;
    }
  }
  return missing;
}

}  // namespace

void addStudyCommand(CLI::App& root, int& exit_code) {
  auto a = std::make_shared<StudyArgs>();
  CLI::App* cmd = root.add_subcommand("study", "a batch whose report is speed against error");
  cmd->footer(
      "The plan is a batch plan with \"reference\" ({\"run\": {overrides}}, {\"path\": DIR} or\n"
      "{\"analytic\": \"flat_cut\"}) and \"metrics\" (normal_rms, tangential_rms, force_rms, normal_peak,\n"
      "removed_volume, rho_rms, depth_rms, surcharge_rms; the first one is the Pareto figure's error).\n"
      "Writes DIR/study.json, study.csv, study.md and pareto.png beside the batch outputs, and\n"
      "convergence.png when study.json's convergence list is not empty: along a product axis of two or\n"
      "more positive numbers, at least two runs other than the reference finished ok with the other\n"
      "axes' values the same. An earlier study's figures in DIR are removed first (with --no-figures too).\n"
      "See docs/batch.md (\"Studies\"). Exit code: 0 ok, 1 a run failed, timed out or was invalid (the\n"
      "study is still written), 2 a malformed plan, an --out refused or bad usage, 130 stopped by SIGINT/SIGTERM/SIGHUP.");
  cmd->add_option("plan", a->plan, "plan file (JSON)")->required();
  cmd->add_option("--out", a->out, "output folder: new, empty, or an earlier study's or batch's (rerun there; --resume)")->required();
  cmd->add_option("--jobs,-j", a->jobs, "worker processes of the local pool")->check(integerIn(1, 1024));
  cmd->add_flag("--resume", a->resume, "reuse runs complete for the same resolved scene and binary");
  // --resume reruns what is missing, --report-only runs nothing: together they were accepted
  // and --resume ignored.
  CLI::Option* resume_opt = cmd->get_option("--resume");
  cmd->add_flag("--report-only", a->report_only, "run nothing: judge the runs already in DIR")->excludes(resume_opt);
  cmd->add_flag("--no-figures", a->no_figures, "write no pareto.png and convergence.png (an earlier study's are removed)");
  cmd->add_flag("--quiet,-q", a->quiet, "no progress line");
  cmd->callback([a, &exit_code]() {
    try {
      const fs::path dir = batch::checkOutFolder(a->out);  // a file, an empty path: exit 2 at once
      const batch::Plan plan = batch::loadPlan(a->plan);
      if (plan.reference.is_null()) throw batch::PlanError(plan.path.string() + ": plan.reference: a study needs one");
      // A reference folder is read before anything runs: a wrong path or a broken forces.json
      // used to fail the report (exit 1) after every run had finished.
      if (plan.reference.contains("path")) {
        fs::path ref = plan.reference["path"].get<std::string>();
        if (ref.is_relative()) ref = plan.path.parent_path() / ref;
        try {
          if (batch::readSeries(ref).t.empty()) throw Error(ref.string() + "/forces.json: no steps");
        } catch (const std::exception& e) {
          throw batch::PlanError(plan.path.string() + ": plan.reference.path: " + e.what());
        }
      }
      int failed = 0;
      std::optional<batch::FolderLock> lock;
      if (a->report_only && fs::is_directory(dir)) {
        // Judged while no batch or study writes there; a Slurm array's tasks may (a report of
        // what has finished so far).
        lock.emplace(dir, "--out", false);
        failed = reportOnlyMissing(plan, dir);
      }
      if (!a->report_only) {
        for (const auto& r : plan.runs)
          if (!r.valid) std::fprintf(stderr, "study: invalid run: %s\n", r.error.c_str());
        lock.emplace(dir);  // before batch.json: one batch or study in DIR at a time
        batch::prepareBatch(plan, dir);
        batch::removeStudyOutputs(dir);  // the last study's report does not describe this plan
        batch::PoolOptions po;
        po.jobs = a->jobs;
        po.resume = a->resume;
        po.progress = !a->quiet;
        const batch::PoolResult r = batch::runLocal(dir, po);
        if (r.stopped) {
          std::fprintf(stderr, "study: stopped by a signal (rerun with --resume)\n");
          exit_code = 130;
          return;
        }
        failed = r.failed + r.timed_out + r.invalid;
      }
      batch::StudyOptions so;
      so.figures = !a->no_figures;
      so.plan = plan.document;
      const json study = batch::buildStudy(dir, so);
      // The runs of DIR that did not finish ok (pending: a Slurm array's tasks not yet run,
      // failed, timed out, outputs unreadable) are not judged: exit 1. Report-only names them
      // (it exited 0 for a half-finished array until 2026-12-25); a study that ran them counts
      // them too, since a run the pool found complete may still fail in collect (its study
      // exited 0 with a run "failed" in study.md).
      int not_ok = 0;
      for (const auto& r : study["runs"]) {
        if (r.value("status", "") == "ok") continue;
        if (a->report_only)
          std::fprintf(stderr, "study: run %s %s is %s in %s: not judged\n", r.value("id", "").c_str(),
                       r.contains("overrides") ? r["overrides"].dump().c_str() : "{}", r.value("status", "").c_str(),
                       dir.string().c_str());
        ++not_ok;
      }
      failed = a->report_only ? failed + not_ok : std::max(failed, not_ok);
      if (!a->quiet) {
        for (const auto& c : study["convergence"])
          std::fprintf(stderr, "study: %s order %s along %s (fixed %s)\n", c["metric"].get<std::string>().c_str(),
                       c["order"].is_null() ? "-" : std::to_string(c["order"].get<double>()).c_str(),
                       c["axis"].get<std::string>().c_str(), c["fixed"].dump().c_str());
        std::fprintf(stderr, "study: wrote %s/study.{json,csv,md}\n", dir.string().c_str());
      }
      exit_code = failed ? 1 : 0;
    } catch (const batch::PlanError& e) {
      std::fprintf(stderr, "terracut study: error: %s\n", e.what());
      exit_code = 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "terracut study: error: %s\n", e.what());
      exit_code = 1;
    }
  });
}

}  // namespace terracut::app
