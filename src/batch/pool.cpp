#include "batch/pool.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>

#include <cmath>
#include <cstdio>
#include <map>
#include <thread>

#include "batch/process.h"
#include "batch/run_id.h"
#include "batch/slurm.h"
#include "core/error.h"
#include "core/file_read.h"
#include "scene/scene.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terracut::batch {

namespace {
// Stop signals received (capped at 2): the first stops the runs with SIGTERM, a second kills
// them (SIGKILL), as a second signal kills `terracut run` itself: a run that takes long to
// reach its next step (loading a large asset, a long step) kept the batch waiting for it.
volatile sig_atomic_t g_stop = 0;
void onStop(int) { g_stop = g_stop >= 1 ? 2 : 1; }
}  // namespace

StopSignals::StopSignals() {
  g_stop = 0;
  struct sigaction sa{};
  sa.sa_handler = onStop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &old_int_);
  sigaction(SIGTERM, &sa, &old_term_);
  // SIGHUP (the terminal or ssh session closed) killed the batch and left its runs, each in a
  // process group of its own that the hang-up does not reach, going on as orphans that wrote
  // outputs without records into runs/. It stops the batch as SIGTERM does; ignored (`nohup`),
  // it stays ignored.
  sigaction(SIGHUP, nullptr, &old_hup_);
  if (old_hup_.sa_handler != SIG_IGN) sigaction(SIGHUP, &sa, nullptr);
}

StopSignals::~StopSignals() {
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
  sigaction(SIGHUP, &old_hup_, nullptr);
}

bool StopSignals::requested() { return g_stop != 0; }
bool StopSignals::repeated() { return g_stop >= 2; }

namespace {


/// The marker file of a `terracut run` output folder (app/output_dir.h, OutputDir::kMarker).
constexpr const char* kRunMarker = ".terracut-run";

struct Running {
  int index = 0;
  std::string id;
  double start = 0;
};

std::vector<std::string> argsFor(const json& br, const fs::path& out) {
  std::vector<std::string> a;
  for (const auto& s : br["args"]) {
    const std::string v = s;
    a.push_back(v == "RUN_DIR" ? out.string() : v);
  }
  return a;
}

void cleanUpAfter(const fs::path& dir, const std::string& id, pid_t pid);

pid_t startRun(const fs::path& dir, const json& batch, const json& br) {
  const std::string id = br["id"];
  const fs::path rd = runDir(dir, id);
  std::error_code ec;
  fs::remove_all(rd, ec);  // a rerun starts from nothing: no stale outputs or record
  fs::create_directories(rd);
  // The run folder is terracut run's own: its marker (app/output_dir.h, OutputDir::kMarker)
  // lets the run replace the folder whole when it succeeds (its run.log and worker.pid go
  // with it; a failed run leaves them, and run.log's last error line is the record's).
  writeTextAtomic(rd / kRunMarker, "written by terracut batch for terracut run\n");
  const pid_t pid = spawn(batch["binary"].get<std::string>(), argsFor(br, rd), rd / "run.log");
  try {
    writeTextAtomic(rd / "worker.pid", std::to_string(pid) + "\n");
  } catch (...) {
    // A full disk: the run must not go on unrecorded after the batch has failed.
    signalGroup(pid, SIGKILL);
    (void)reap(pid);
    cleanUpAfter(dir, id, pid);
    throw;
  }
  return pid;
}

/// After run process `pid` of run `id` was reaped: its worker.pid, and the staging folders
/// `terracut run` makes beside its --out (`.<id>.partial-<pid>`, `.<id>.old-<pid>`;
/// app/output_dir.h), which a run killed by a signal (a timeout's SIGKILL, a crash) cannot
/// remove itself. The run process is `terracut run` itself (spawn execs it), so the pid in
/// the names is the one reaped; the process is gone, nothing else writes there.
void cleanUpAfter(const fs::path& dir, const std::string& id, pid_t pid) {
  std::error_code ec;
  fs::remove(runDir(dir, id) / "worker.pid", ec);
  for (const char* kind : {".partial-", ".old-"})
    fs::remove_all(dir / "runs" / ("." + id + kind + std::to_string(pid)), ec);
}

RunRecord finishRun(const fs::path& dir, const json& batch, const json& br, pid_t pid, const ChildResult& c,
                    double wall, bool timed_out, const json& slurm) {
  RunRecord r;
  r.id = br["id"];
  r.exit_code = c.exit_code;
  r.wall_s = wall;
  r.peak_rss_mb = c.peak_rss_mb;
  r.scene_hash = br["scene_hash"];
  r.binary_hash = batch["binary_hash"];
  r.render = batch.value("render", false);
  r.slurm = slurm;
  const fs::path rd = runDir(dir, r.id);
  if (timed_out) {
    r.status = "timeout";
    // The wall time to a tenth of a second: a limit of 0.5 s read "after 1 s".
    char buf[48];
    std::snprintf(buf, sizeof buf, "timed out after %.1f s", wall);
    r.error = buf;
  } else if (c.exit_code == 0) {
    r.status = "ok";
  } else {
    r.status = "failed";
    r.error = c.signal ? "killed by signal " + std::to_string(c.signal) + " (" + strsignal(c.signal) + ")"
                       : errorLine(rd / "run.log");
    if (r.error.empty()) r.error = "exit code " + std::to_string(c.exit_code);
  }
  cleanUpAfter(dir, r.id, pid);
  writeRecord(dir, r);
  return r;
}

class ProgressLine {
 public:
  ProgressLine(int total, bool on) : total_(total), on_(on), tty_(::isatty(2)), t0_(nowSeconds()) {}
  /// The counts as the final line names them (cmd_batch.cpp): ok, failed, timed out.
  void show(int ok, int failed, int timed_out, int running, bool force = false) {
    if (!on_) return;
    const double t = nowSeconds() - t0_;
    const int finished = ok + failed + timed_out;
    if (!force && tty_ && t - last_ < 0.5) return;
    if (!force && !tty_ && finished == last_count_) return;
    last_ = t;
    last_count_ = finished;
    const int left = total_ - finished;
    char eta[64] = "";
    if (finished > 0 && left > 0) std::snprintf(eta, sizeof eta, ", ~%.0f s left", t / double(finished) * double(left));
    std::fprintf(stderr, "%sbatch: %d ok, %d failed, %d timed out, %d left (%d running), %.1f s elapsed%s%s",
                 tty_ ? "\r" : "", ok, failed, timed_out, left, running, t, eta, tty_ ? "   " : "\n");
  }
  void end() {
    if (on_ && tty_) std::fprintf(stderr, "\n");
  }

 private:
  int total_;
  bool on_, tty_;
  double t0_, last_ = -1;
  int last_count_ = -1;
};

}  // namespace

fs::path checkOutFolder(const std::string& out, const std::string& option) {
  if (out.empty()) throw PlanError(option + ": empty path; give the folder for the batch's outputs");
  const fs::path dir = fs::absolute(out).lexically_normal();
  const std::string shown = option + " " + out;
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);  // through a link: its target
  if (!fs::exists(st)) {
    if (fs::is_symlink(fs::symlink_status(dir, ec)))
      throw PlanError(shown + " is a symbolic link to " + fs::read_symlink(dir, ec).string() +
                      ", which does not exist; create that folder, or give another path");
    return dir;  // made by prepareBatch (a path where no folder can be made is refused there)
  }
  if (!fs::is_directory(st)) throw PlanError(shown + " exists and is not a folder; give a folder path");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw PlanError(shown + ": the folder is not writable; give a folder you may write to");
  const bool empty = fs::is_empty(dir, ec);
  if (ec) throw PlanError(shown + ": cannot read the folder (" + ec.message() + ")");
  if (empty) return dir;
  // A folder `terracut run` wrote (its marker, app/output_dir.h): the next `run --out` there
  // replaces the folder whole, which would delete the batch.
  if (fs::exists(dir / kRunMarker, ec)) {
    throw PlanError(shown + " is the output folder of a terracut run (it holds " + kRunMarker +
                    "): a batch there would mix with the run's outputs, and the next `terracut run --out` into it "
                    "would delete the whole batch; give a new or empty folder");
  }
  // A folder of an earlier batch or study (its batch.json): rerun, or --resume, there.
  const std::string new_or_batch =
      "give a new or empty folder, or the folder of an earlier batch or study to rerun it there (with --resume: "
      "only its runs that are not complete)";
  if (!fs::exists(dir / "batch.json", ec)) {
    throw PlanError(shown + " is a non-empty folder that no terracut batch or study made (it has no batch.json): a "
                    "batch writes batch.json, manifest.json, manifest.csv, runs/ and slurm/ there, replacing files "
                    "of those names; " + new_or_batch);
  }
  try {
    const json b = readBatchJson(dir);
    if (!b.contains("binary_hash") || !b.contains("plan")) throw PlanError("no \"binary_hash\" or \"plan\"");
  } catch (const PlanError& e) {
    throw PlanError(shown + " holds a batch.json that terracut batch did not write (" + e.what() + "); " +
                    new_or_batch);
  }
  return dir;
}

FolderLock::FolderLock(const fs::path& dir, const std::string& option, bool slurm_check) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd_ < 0) return;  // no folder: prepareBatch says why
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK) {
    ::close(fd_);
    fd_ = -1;
    throw PlanError(option + " " + dir.string() + " is in use by another terracut batch or study (or by a run of one that "
                    "was killed and still runs): wait for it to end, or give another folder");
  }
  // An array submitted by an earlier `batch --slurm` holds no lock: its tasks start later, on
  // other nodes. Asked of squeue, under the lock (docs/batch.md, "The batch folder").
  if (const std::string job = slurm_check ? activeSlurmJob(dir) : std::string(); !job.empty()) {
    ::close(fd_);
    fd_ = -1;
    throw PlanError(option + " " + dir.string() + " is in use by Slurm job " + job +
                    " (submitted by `terracut batch --slurm` there; squeue lists tasks of it still pending or running): "
                    "wait for it to end, cancel it (scancel " + job + "), or give another folder");
  }
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) ::close(fd_);
}

json prepareBatch(const Plan& plan, const fs::path& dir) {
  (void)checkOutFolder(dir.string());
  // A run's folder is replaced whole when the run starts, and every run reads the base scene
  // (and its assets) when it starts: a base scene inside DIR/runs (a run's scene.resolved.json,
  // which loads back as a scene) was deleted by the first run that replaced its folder, and
  // every run failed. The same test as `terracut run`'s for its --out (core/file_read.h).
  const fs::path runs = dir / "runs";
  auto refuse = [&](const std::string& what, const std::string& path) {
    if (liesInside(runs, path))
      throw PlanError(what + " " + path + " lies in " + runs.string() +
                      ", whose run folders this batch replaces; copy it out of the batch folder first");
  };
  refuse("plan.scene", plan.scene.string());
  try {
    const Scene base = loadScene(plan.scene.string());  // its assets; a run may still mend a base that fails
    refuse("the base scene's terrain.path", base.terrain.path);
    if (const MeshShape* m = base.tool.shape.mesh()) refuse("the base scene's tool.shape.path", m->path);
  } catch (const PlanError&) {
    throw;
  } catch (const Error&) {
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    throw PlanError("--out " + dir.string() + ": cannot create the folder (" + ec.message() +
                    "); give a path where a folder can be made");
  }
  (void)checkOutFolder(dir.string());  // writable, now that it exists
  const fs::path exe = selfExe();
  json batch = batchJson(plan, exe, fileHash(exe));
  writeBatchJson(dir, batch);  // first: from here on the folder is a batch folder
  fs::create_directories(dir / "runs");
  return batch;
}

RunRecord executeRun(const fs::path& dir, const json& batch, int index, double timeout_s, const json& slurm,
                     bool* stopped) {
  const json& br = batch["runs"][size_t(index)];
  const double t0 = nowSeconds();
  const pid_t pid = startRun(dir, batch, br);
  if (timeout_s <= 0 && !stopped) return finishRun(dir, batch, br, pid, reap(pid), nowSeconds() - t0, false, slurm);
  while (true) {
    // Poll this child, with a timeout and a stop check every 20 ms.
    ChildResult c;
    if (tryReap(pid, c) == pid) return finishRun(dir, batch, br, pid, c, nowSeconds() - t0, false, slurm);
    if (stopped && StopSignals::requested()) {
      // Stopped (a Slurm time limit's SIGTERM, scancel, a kill): the run is in a process group
      // of its own, which a signal to this process alone does not reach; it would run on as an
      // orphan. SIGTERM it, as the pool does, reap it and leave no record (resume redoes it).
      signalGroup(pid, SIGTERM);
      bool killed = false;
      while (tryReap(pid, c) != pid) {
        if (StopSignals::repeated() && !killed) {
          signalGroup(pid, SIGKILL);
          killed = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      cleanUpAfter(dir, br["id"].get<std::string>(), pid);
      *stopped = true;
      RunRecord r;
      r.id = br["id"].get<std::string>();
      r.status = "stopped";
      return r;
    }
    if (timeout_s > 0 && nowSeconds() - t0 > timeout_s) {
      signalGroup(pid, SIGKILL);
      return finishRun(dir, batch, br, pid, reap(pid), nowSeconds() - t0, true, slurm);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

namespace {
/// The pool's loop: start runs up to `jobs`, reap them, record them (runLocal, below).
void poolLoop(const fs::path& dir, const json& batch, const std::vector<int>& todo, int jobs, double timeout,
              ProgressLine& progress, std::map<pid_t, Running>& running, size_t& next, PoolResult& res);
}  // namespace

PoolResult runLocal(const fs::path& dir, const PoolOptions& opt) {
  const json batch = readBatchJson(dir);
  const double timeout = opt.timeout_s > 0 ? opt.timeout_s : batch.value("timeout_s", 0.0);
  PoolResult res;
  std::vector<int> todo;
  for (const auto& br : batch["runs"]) {
    if (!br["valid"].get<bool>()) {
      ++res.invalid;
      continue;
    }
    const std::string id = br["id"];
    if (opt.resume && runComplete(dir, id, br["scene_hash"], batch["binary_hash"], batch.value("render", false))) {
      ++res.skipped;
      continue;
    }
    if (!opt.resume) {
      // A fresh batch forgets old records: a record left from another plan must not count.
      std::error_code ec;
      fs::remove(recordPath(dir, id), ec);
    }
    todo.push_back(br["index"].get<int>());
  }
  // Before the first progress line, whose "left" counts only the runs to do: what the plan's
  // other runs are (printed after the pool had finished before, so that a resumed batch of 40
  // runs read "0 ok, ..., 4 left" with nothing to say where the other 36 were).
  if (opt.progress && (res.skipped > 0 || res.invalid > 0)) {
    std::string what;
    if (res.skipped > 0) what += std::to_string(res.skipped) + " runs already complete (resume), ";
    if (res.invalid > 0) what += std::to_string(res.invalid) + " invalid (not run), ";
    std::fprintf(stderr, "batch: %s%zu to run\n", what.c_str(), todo.size());
  }
  const int jobs = std::max(1, opt.jobs);
  StopSignals signals;
  ProgressLine progress(int(todo.size()), opt.progress);
  std::map<pid_t, Running> running;
  size_t next = 0;
  try {
    poolLoop(dir, batch, todo, jobs, timeout, progress, running, next, res);
  } catch (...) {
    // A record, a run folder or a worker.pid the file system did not take (a full disk): the
    // batch fails (exit 1), and its running runs must not go on as orphans writing into runs/
    // without records. They are stopped as for SIGTERM, reaped and their staging removed.
    for (const auto& [pid, r] : running) signalGroup(pid, SIGTERM);
    for (const auto& [pid, r] : running) {
      try {
        (void)reap(pid);
      } catch (const std::exception&) {  // not our child any more: nothing to wait for
      }
      cleanUpAfter(dir, r.id, pid);
    }
    throw;
  }
  res.not_run += int(todo.size() - next);
  progress.end();
  collect(dir);
  return res;
}

namespace {

void poolLoop(const fs::path& dir, const json& batch, const std::vector<int>& todo, int jobs, double timeout,
              ProgressLine& progress, std::map<pid_t, Running>& running, size_t& next, PoolResult& res) {
  bool killed = false;  // a second stop signal: the running runs got SIGKILL
  while ((!res.stopped && next < todo.size()) || !running.empty()) {
    if (g_stop && !res.stopped) {
      res.stopped = true;
      for (const auto& [pid, r] : running) signalGroup(pid, SIGTERM);
    }
    if (g_stop >= 2 && !killed) {
      killed = true;
      for (const auto& [pid, r] : running) signalGroup(pid, SIGKILL);  // reaped below, staging removed
    }
    while (!res.stopped && next < todo.size() && int(running.size()) < jobs) {
      const json& br = batch["runs"][size_t(todo[next])];
      const pid_t pid = startRun(dir, batch, br);
      running[pid] = {todo[next], br["id"], nowSeconds()};
      ++next;
    }
    ChildResult c;
    const pid_t pid = reapAny(c);
    if (pid > 0) {
      auto it = running.find(pid);
      if (it == running.end()) continue;  // not one of ours
      const Running run = it->second;
      running.erase(it);  // reaped: not among the runs to stop should its record fail
      const json& br = batch["runs"][size_t(run.index)];
      if (res.stopped) {
        // Stopped by us: no record, so the run counts as not done (resume redoes it).
        cleanUpAfter(dir, run.id, pid);
        ++res.not_run;
      } else {
        const bool timed_out = timeout > 0 && nowSeconds() - run.start > timeout;
        const RunRecord r = finishRun(dir, batch, br, pid, c, nowSeconds() - run.start, timed_out, nullptr);
        if (r.status == "ok") ++res.ok;
        else if (r.status == "timeout") ++res.timed_out;
        else ++res.failed;
      }
      progress.show(res.ok, res.failed, res.timed_out, int(running.size()), true);
      continue;
    }
    if (timeout > 0)
      for (const auto& [p, r] : running)
        if (nowSeconds() - r.start > timeout) signalGroup(p, SIGKILL);  // reaped (as timeout) above
    progress.show(res.ok, res.failed, res.timed_out, int(running.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

}  // namespace terracut::batch
