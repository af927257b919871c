// Local execution of a batch: a pool of N worker processes, each one `terracut run` started
// by fork/exec, so a failed or crashed run fails alone (docs/batch.md).
#pragma once

#include <signal.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "batch/manifest.h"
#include "batch/plan.h"

namespace terracut::batch {

struct PoolOptions {
  int jobs = 1;              ///< worker processes at once
  bool resume = false;       ///< skip runs complete for the same resolved scene and binary
  double timeout_s = 0.0;    ///< per-run wall-clock limit [s]; 0: the plan's (0: none)
  bool progress = true;      ///< progress line on stderr
};

struct PoolResult {
  int ok = 0, failed = 0, timed_out = 0, skipped = 0, invalid = 0, not_run = 0;
  bool stopped = false;      ///< SIGINT/SIGTERM arrived: running runs were stopped, none started
};

/// The batch or study folder `--out` (the text as given), checked before anything is written
/// (docs/batch.md, "The batch folder"); returns it absolute. It may be missing, an empty
/// folder, or the folder of an earlier batch or study (its batch.json, for a rerun or
/// --resume). Throws PlanError (exit code 2) naming `option` and the path, and how to go on,
/// when it is empty, a file (or a link to one, or to nothing), a folder that is not writable,
/// a `terracut run` output folder (its .terracut-run marker) or any other non-empty folder.
std::filesystem::path checkOutFolder(const std::string& out, const std::string& option = "--out");

/// An exclusive lock on the batch folder `dir` for the object's lifetime (flock(2) on the folder
/// itself: no file is made, and the kernel lets it go when the process ends, also by SIGKILL).
/// `terracut batch PLAN --out DIR` and `terracut study` take it before they write batch.json:
/// a second one on the same DIR removed the first's running run folders, reran its runs and
/// rewrote batch.json under it. Creates `dir` when missing (prepareBatch names a failure).
/// Throws PlanError (exit code 2) naming `option` and the path when another process holds it;
/// a file system without locks (some network mounts) gives no lock and no error. The runs
/// inherit the lock, so an orphan run of a killed batch keeps it until it ends.
/// With `slurm_check`, a folder whose earlier `batch --slurm` array squeue still lists
/// (activeSlurmJob, slurm.h) is refused the same way: its tasks hold no lock (study
/// --report-only, which writes only its report, goes on).
class FolderLock {
 public:
  explicit FolderLock(const std::filesystem::path& dir, const std::string& option = "--out", bool slurm_check = true);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

/// Make DIR (checked with checkOutFolder; a folder that cannot be created is a PlanError naming
/// --out) and write DIR/batch.json for the plan (the binary is this executable); returns it.
nlohmann::json prepareBatch(const Plan& plan, const std::filesystem::path& dir);

/// Run every valid run of DIR/batch.json (resume: except the complete ones) on a local pool,
/// then collect the manifest. Installs SIGINT/SIGTERM handlers for its duration.
PoolResult runLocal(const std::filesystem::path& dir, const PoolOptions& opt);

/// SIGINT/SIGTERM/SIGHUP set a flag for the object's lifetime, which requested() reads (and a
/// second one repeated()); the
/// old handlers come back after (an ignored SIGHUP, `nohup`, stays ignored). runLocal holds
/// one; runTask (slurm.h) too.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  static bool requested();
  static bool repeated();  ///< a second signal arrived: kill the runs that are stopping (SIGKILL)

 private:
  struct sigaction old_int_{}, old_term_{}, old_hup_{};
};

/// Run one run of DIR/batch.json (by index) to its end in this process's child and write its
/// record; `slurm` is stored in the record (Slurm array tasks). Returns the record.
/// With `stopped`, a StopSignals::requested() while the run runs stops it: the run gets
/// SIGTERM (its process group), is reaped and its staging removed, no record is written,
/// *stopped is set and the record returned has status "stopped".
RunRecord executeRun(const std::filesystem::path& dir, const nlohmann::json& batch, int index, double timeout_s,
                     const nlohmann::json& slurm = nullptr, bool* stopped = nullptr);

}  // namespace terracut::batch
