// `terracut batch` end to end on tiny scenes (src/app/cmd_batch.cpp over src/batch/): a
// 4-run plan with one bad override on a local pool of 2, --resume rerunning nothing, a run
// killed by SIGKILL redone by --resume, a rerun's manifest equal to the first but for
// timings, the same plan through a local single-node Slurm (tools/local_slurm.sh), a
// 10,000-run Slurm dry run planned as one array of several runs per task, timed-out and killed
// runs leaving no staging folder, the values and folders refused before anything is written
// (control characters in the script, --max-parallel, --out), and the study's figures and
// convergence counts.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "batch/pool.h"
#include "sim/sim_helpers.h"
#include "test_process.h"

using namespace terracut::simtest;
using nlohmann::json;

namespace {

/// The 4-run plan: slice widths 0.1 and 0.2, phi 30, and a run with an unknown key.
fs::path writePlan(const fs::path& dir) {
  json scene = tinyCutScene();
  writeText(dir / "scene.json", scene.dump(2));
  const json plan = json::parse(R"({"scene": "scene.json", "set": {"duration": 0.1},
      "product": {"cutting.slice_width": [0.1, 0.2]},
      "runs": [{"soil.phi_deg": 30}, {"soil.no_such_key": 1}]})");
  writeText(dir / "plan.json", plan.dump(2));
  return dir / "plan.json";
}

/// The manifest without what differs between two executions of the same runs: timings
/// (wall_s, ms per step), peak memory and the Slurm job ids.
json stripTimings(json m) {
  for (auto& r : m["runs"]) {
    r.erase("wall_s");
    r.erase("peak_rss_mb");
    r.erase("slurm");
    if (r["metrics"].is_object()) {
      r["metrics"].erase("paper_scope_ms_per_step");
      r["metrics"].erase("total_ms_per_step");
    }
  }
  return m;
}

/// The tiny cut (dir/scene.json) and a study of it, dir/<name>, over slice widths 0.1 and 0.2 m
/// for 0.04 s against a reference run with slices of `reference_width` [m], judged by
/// `metrics` (a JSON list of names). Returns the plan's path.
fs::path writeSliceStudy(const fs::path& dir, const std::string& name, double reference_width,
                         const std::string& metrics) {
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  const json plan = {{"scene", "scene.json"},
                     {"set", {{"duration", 0.04}}},
                     {"product", {{"cutting.slice_width", {0.1, 0.2}}}},
                     {"reference", {{"run", {{"cutting.slice_width", reference_width}}}}},
                     {"metrics", json::parse(metrics)}};
  writeText(dir / name, plan.dump(2));
  return dir / name;
}

const json* runById(const json& manifest, const std::string& id) {
  for (const auto& r : manifest["runs"])
    if (r["id"] == id) return &r;
  return nullptr;
}

/// The bad run's id: the one whose overrides carry soil.no_such_key.
std::string badId(const json& manifest) {
  for (const auto& r : manifest["runs"])
    if (r["overrides"].contains("soil.no_such_key")) return r["id"];
  return "";
}

void checkFirstManifest(const json& m, const fs::path& out) {
  REQUIRE(m["runs"].size() == 4);
  int ok = 0;
  for (const auto& r : m["runs"]) {
    const std::string id = r["id"];
    if (r["status"] == "ok") {
      ++ok;
      CHECK(r["exit_code"] == 0);
      for (const char* f : {"forces.json", "summary.json", "scene.resolved.json", "timings.json", "batch_run.json"})
        CHECK_MESSAGE(fs::exists(out / "runs" / id / f), id << " lacks " << f);
      CHECK(r["metrics"]["steps"] == 5);  // duration 0.1 s at dt 0.02 s
      CHECK(r["metrics"]["normal_peak"].get<double>() > 0);
      CHECK(r["peak_rss_mb"].get<double>() > 0);
    }
  }
  CHECK(ok == 3);
  const json* bad = runById(m, badId(m));
  REQUIRE(bad != nullptr);
  CHECK((*bad)["status"] == "failed");
  CHECK((*bad)["exit_code"] == 2);
  CHECK((*bad)["error"].get<std::string>().find("soil.no_such_key") != std::string::npos);
  CHECK((*bad)["error"].get<std::string>().find(badId(m)) != std::string::npos);
}

/// The hidden entries of DIR/runs: `terracut run`'s staging folders (.<id>.partial-<pid>) left
/// behind by a run that was killed.
std::string hiddenInRuns(const fs::path& out) {
  std::string names;
  for (const auto& e : fs::directory_iterator(out / "runs"))
    if (e.path().filename().string().rfind('.', 0) == 0) names += e.path().filename().string() + " ";
  return names;
}

/// Poll (up to `limit_s`) until `pred` holds; a guard against hangs, not a timed assertion.
template <class F>
bool waitFor(F pred, double limit_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!pred()) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

}  // namespace

namespace {
// Starts `terracut batch PLAN --out OUT [extra...] --quiet` in a child process and returns its
// pid (-1 when fork fails); with `ignore_hup` the child ignores SIGHUP before the exec, as
// nohup does.
pid_t spawnBatch(const fs::path& plan, const fs::path& out, const std::vector<std::string>& extra = {},
                 bool ignore_hup = false) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  if (ignore_hup) ::signal(SIGHUP, SIG_IGN);
  std::vector<std::string> args = {TERRACUT_BINARY, "batch", plan.string(), "--out", out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  args.push_back("--quiet");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv(TERRACUT_BINARY, argv.data());
  std::_Exit(127);
}

// `terracut batch DIR/plan.json --out OUT --slurm --dry-run --max-array-size N`: a Slurm
// folder whose one task holds every run of the plan (N = 1), or a task per run (N at least
// the run count); returns its batch.json.
json slurmDryRun(const fs::path& dir, const fs::path& out, int max_array_size = 1) {
  const CommandResult dry = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() +
                                            "\" --slurm --dry-run --max-array-size " + std::to_string(max_array_size) +
                                            " --quiet",
                                        dir);
  REQUIRE_MESSAGE(dry.code == 0, dry.err);
  return readJson(out / "batch.json");
}

// Sends `signal` to `proc` (a batch or a batch task) and waits for it: it must exit 130, not die
// of the signal, and leave no orphan, i.e. its run `run` no longer exists (a leftover one is
// killed, so that it cannot write into the next test's folders). `what` names `proc`.
void stopAndCheck(pid_t proc, int signal, pid_t run, const char* what) {
  REQUIRE(::kill(proc, signal) == 0);
  int status = 0;
  REQUIRE(::waitpid(proc, &status, 0) == proc);
  CHECK_MESSAGE(WIFEXITED(status), "the " << what << " died of signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0));
  if (WIFEXITED(status)) CHECK(WEXITSTATUS(status) == 130);
  const bool orphan = ::kill(run, 0) == 0;
  CHECK_FALSE_MESSAGE(orphan, "run " << run << " still runs after its " << what << " ended");
  if (orphan) {
    ::kill(-run, SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}
}  // namespace

TEST_CASE("batch: 4-run plan, one bad override, --jobs 2, then --resume reruns nothing and a full rerun gives the same manifest but for timings") {
  const fs::path dir = scratchDir("batch_pool");
  const fs::path plan = writePlan(dir);
  const fs::path out = dir / "out";
  const CommandResult r1 = runTerracut("batch \"" + plan.string() + "\" --out \"" + out.string() + "\" --jobs 2 --quiet", dir);
  CHECK_MESSAGE(r1.code == 1, r1.err);  // a run failed
  const json m1 = readJson(out / "manifest.json");
  checkFirstManifest(m1, out);
  CHECK(readText(out / "manifest.csv").find("soil.no_such_key") != std::string::npos);

  // --resume: every valid run is complete for this scene and binary, none is rerun (their
  // records, with wall times to the microsecond, stay byte for byte).
  std::map<std::string, std::string> records;
  for (const auto& r : m1["runs"])
    if (r["status"] == "ok") records[r["id"]] = readText(out / "runs" / r["id"].get<std::string>() / "batch_run.json");
  const CommandResult r2 = runTerracut("batch \"" + plan.string() + "\" --out \"" + out.string() + "\" --jobs 2 --resume", dir);
  CHECK_MESSAGE(r2.code == 1, r2.err);
  // Said before the progress line, with the invalid run and the count to do (after the
  // pool had finished before, without them).
  const size_t said = r2.err.find("batch: 3 runs already complete (resume), 1 invalid (not run), 0 to run\n");
  CHECK_MESSAGE(said != std::string::npos, r2.err);
  CHECK_MESSAGE(said < r2.err.find(" ok, "), r2.err);
  for (const auto& [id, text] : records) CHECK(readText(out / "runs" / id / "batch_run.json") == text);
  const json m2 = readJson(out / "manifest.json");
  CHECK(m2 == m1);

  // A full rerun into a new folder: the same manifest but for timings, the same forces.
  const fs::path out3 = dir / "out3";
  const CommandResult r3 = runTerracut("batch \"" + plan.string() + "\" --out \"" + out3.string() + "\" --jobs 2 --quiet", dir);
  CHECK(r3.code == 1);
  const json m3 = readJson(out3 / "manifest.json");
  CHECK(stripTimings(m3) == stripTimings(m1));
  for (const auto& [id, text] : records)
    CHECK(readText(out3 / "runs" / id / "forces.json") == readText(out / "runs" / id / "forces.json"));
  removeScratch(dir);
}

TEST_CASE("batch --resume: a plan turned to \"render\": true reruns its runs, which then have frames") {
  // `render` reaches the run as --no-render, outside the resolved scene and its hash: the
  // runs were taken as complete and stayed without frames.
  const fs::path dir = scratchDir("batch_resume_render");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  json plan = json::parse(R"({"scene": "scene.json", "runs": [{}],
      "set": {"duration": 0.04, "render.enabled": true, "render.width": 16, "render.height": 16}})");
  writeText(dir / "plan.json", plan.dump(2));
  const fs::path out = dir / "out";
  const std::string cmd = "batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\" --resume";
  const CommandResult first = runTerracut(cmd, dir);
  REQUIRE_MESSAGE(first.code == 0, first.err);
  const std::string id = readJson(out / "batch.json")["runs"][0]["id"];
  CHECK_FALSE(fs::exists(out / "runs" / id / "frames"));  // "render" false, the default
  plan["render"] = true;
  writeText(dir / "plan.json", plan.dump(2));
  const CommandResult second = runTerracut(cmd, dir);
  CHECK_MESSAGE(second.code == 0, second.err);
  CHECK_MESSAGE(second.err.find("already complete") == std::string::npos, second.err);
  CHECK(fs::exists(out / "runs" / id / "frames" / "frame_00000.png"));
  const CommandResult third = runTerracut(cmd, dir);  // now complete as the plan asks
  CHECK_MESSAGE(third.err.find("1 runs already complete") != std::string::npos, third.err);
  removeScratch(dir);
}

TEST_CASE("batch --resume redoes a run whose outputs cannot be read") {
  // runComplete only checked that the four files existed: a forces.json cut short (or a NaN in
  // summary.json) was "already complete" on every --resume, and failed in collect each time.
  const fs::path dir = scratchDir("batch_resume_unreadable");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "product": {"soil.phi_deg": [30, 32, 34]}})");
  const fs::path out = dir / "out";
  const std::string cmd = "batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\" --resume";
  REQUIRE_MESSAGE(runTerracut(cmd, dir).code == 0, "first batch");
  const json batch = readJson(out / "batch.json");
  const std::string cut = batch["runs"][1]["id"], nan = batch["runs"][2]["id"];
  const std::string forces = readText(out / "runs" / cut / "forces.json");
  writeText(out / "runs" / cut / "forces.json", forces.substr(0, 300));
  std::string summary = readText(out / "runs" / nan / "summary.json");
  const size_t at = summary.find("\"paper_scope_median_ms\": ");
  REQUIRE(at != std::string::npos);
  summary.replace(at, summary.find_first_of(",\n}", at) - at, "\"paper_scope_median_ms\": NaN");
  writeText(out / "runs" / nan / "summary.json", summary);
  const CommandResult collect = runTerracut("batch collect \"" + out.string() + "\"", dir);
  CHECK(collect.code == 1);
  const CommandResult r = runTerracut(cmd, dir);
  CHECK_MESSAGE(r.code == 0, r.err);
  CHECK_MESSAGE(r.err.find("batch: 1 runs already complete (resume), 2 to run") != std::string::npos, r.err);
  CHECK(readText(out / "runs" / cut / "forces.json") == forces);  // redone: the same bytes
  for (const auto& e : readJson(out / "manifest.json")["runs"]) CHECK_MESSAGE(e["status"] == "ok", e.dump());
  // A batch.json edited by hand: a run entry without "valid" read as null in one command and
  // as a number in another (undefined behaviour), with a raw type error and exit 1.
  json edited = readJson(out / "batch.json");
  edited["runs"][1].erase("valid");
  writeText(out / "batch.json", edited.dump(1));
  for (const std::string& sub : {"batch collect \"" + out.string() + "\"", cmd}) {
    INFO(sub);
    const CommandResult bad = runTerracut(sub, dir);
    CHECK(bad.code == 2);
    CHECK_MESSAGE(bad.err.find("batch.json: runs[1].\"valid\" must be true or false") != std::string::npos, bad.err);
  }
  removeScratch(dir);
}

TEST_CASE("batch --resume reruns a run whose heightmap changed (asset bytes are part of the scene hash)") {
  // The resolved scene holds the heightmap's path only: a ground edited between a batch and
  // its --resume was taken as complete, its forces those of the old ground.
  const fs::path dir = scratchDir("batch_resume_asset");
  json scene = tinyCutScene();
  scene["grid"] = json::parse(R"({"dx": 0.1, "min": [0.5, 0.5, -1], "max": [5, 3.5, 0.6]})");
  scene["terrain"] = json::parse(R"({"type": "heightmap", "path": "ground.pgm", "size": [6, 4], "height_range": [-0.5, 0.5]})");
  scene["tool"]["pose"]["position"] = json::array({1.5, 2.0, -0.3});
  writeText(dir / "scene.json", scene.dump(2));
  auto ground = [&](unsigned char grey) { writeText(dir / "ground.pgm", "P5\n4 4\n255\n" + std::string(16, char(grey))); };
  ground(128);
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "runs": [{}]})");
  const fs::path out = dir / "out";
  const std::string cmd = "batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\" --resume";
  const CommandResult first = runTerracut(cmd, dir);
  REQUIRE_MESSAGE(first.code == 0, first.err);
  const std::string id = readJson(out / "batch.json")["runs"][0]["id"];
  const std::string low = readText(out / "runs" / id / "forces.json");
  const CommandResult same = runTerracut(cmd, dir);
  CHECK_MESSAGE(same.err.find("1 runs already complete") != std::string::npos, same.err);
  ground(200);  // the ground 0.28 m higher: a deeper cut
  const CommandResult again = runTerracut(cmd, dir);
  CHECK_MESSAGE(again.code == 0, again.err);
  CHECK_MESSAGE(again.err.find("already complete") == std::string::npos, again.err);
  CHECK(readText(out / "runs" / id / "forces.json") != low);
  removeScratch(dir);
}

TEST_CASE("batch: a base scene inside the batch's own run folders is refused before anything is removed") {
  // A run's scene.resolved.json loads back as a scene; as the base scene of a batch into the
  // same folder it was deleted when its run's folder was replaced, and every run failed.
  const fs::path dir = scratchDir("batch_scene_in_runs");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "product": {"soil.phi_deg": [30, 32]}})");
  const fs::path out = dir / "out";
  REQUIRE(runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\" --quiet", dir).code == 0);
  const std::string id = readJson(out / "batch.json")["runs"][0]["id"];
  const fs::path inner = out / "runs" / id / "scene.resolved.json";
  const std::string bytes = readText(inner), batch_json = readText(out / "batch.json");
  writeText(dir / "self.json", json({{"scene", inner.string()}, {"product", {{"soil.phi_deg", {30, 32}}}}}).dump());
  const CommandResult r = runTerracut("batch \"" + (dir / "self.json").string() + "\" --out \"" + out.string() + "\"", dir);
  CHECK(r.code == 2);
  CHECK_MESSAGE(r.err.find("whose run folders this batch replaces; copy it out of the batch folder first") != std::string::npos, r.err);
  CHECK(readText(inner) == bytes);
  CHECK(readText(out / "batch.json") == batch_json);
  // Into another folder the same scene is fine.
  const CommandResult other = runTerracut("batch \"" + (dir / "self.json").string() + "\" --out \"" + (dir / "out2").string() + "\" --quiet", dir);
  CHECK_MESSAGE(other.code == 0, other.err);
  // A base scene outside whose heightmap lies in a run folder: the same (its run reads it).
  const fs::path ground = out / "runs" / id / "ground.pgm";
  writeText(ground, "P5\n4 4\n255\n" + std::string(16, char(128)));
  json hm = tinyCutScene();
  hm["terrain"] = {{"type", "heightmap"}, {"path", ground.string()}, {"size", {6, 4}}, {"height_range", {-0.5, 0.5}}};
  writeText(dir / "hm_scene.json", hm.dump(2));
  writeText(dir / "hm.json", R"({"scene": "hm_scene.json", "runs": [{}]})");
  const CommandResult a = runTerracut("batch \"" + (dir / "hm.json").string() + "\" --out \"" + out.string() + "\"", dir);
  CHECK(a.code == 2);
  CHECK_MESSAGE(a.err.find("the base scene's terrain.path " + ground.string() + " lies in") != std::string::npos, a.err);
  CHECK(fs::exists(ground));
  removeScratch(dir);
}

TEST_CASE("batch: a run killed by SIGKILL fails alone and --resume redoes it") {
  const fs::path dir = scratchDir("batch_kill");
  json scene = tinyCutScene();
  writeText(dir / "scene.json", scene.dump(2));
  // One long run (1,000 steps of the tiny cut at dx 0.05) beside a short one.
  writeText(dir / "plan.json", json::parse(R"({"scene": "scene.json",
      "runs": [{"duration": 0.1}, {"duration": 2.0, "dt": 0.002, "grid.dx": 0.05}]})").dump(2));
  const fs::path out = dir / "out";
  const std::string cmd = std::string("\"") + TERRACUT_BINARY + "\" batch \"" + (dir / "plan.json").string() +
                          "\" --out \"" + out.string() + "\" --jobs 2 --quiet >/dev/null 2>&1 &";
  REQUIRE(std::system(cmd.c_str()) == 0);
  // Find the long run's worker and kill it.
  const json batch = [&] {
    REQUIRE(waitFor([&] { return fs::exists(out / "batch.json"); }, 60));
    return readJson(out / "batch.json");
  }();
  std::string long_id;
  for (const auto& r : batch["runs"])
    if (r["overrides"]["duration"] == 2.0) long_id = r["id"];
  const fs::path pidfile = out / "runs" / long_id / "worker.pid";
  REQUIRE(waitFor([&] { return fs::exists(pidfile) && !readText(pidfile).empty(); }, 60));
  const int pid = std::stoi(readText(pidfile));
  // Killed once it has made its staging folder (at its start, before the first step).
  REQUIRE(waitFor([&] { return fs::exists(out / "runs" / ("." + long_id + ".partial-" + std::to_string(pid))); }, 60));
  REQUIRE(::kill(pid, SIGKILL) == 0);
  REQUIRE(waitFor([&] { return fs::exists(out / "manifest.json"); }, 120));
  const json m1 = readJson(out / "manifest.json");
  const json* killed = runById(m1, long_id);
  REQUIRE(killed != nullptr);
  CHECK((*killed)["status"] == "failed");
  CHECK((*killed)["error"].get<std::string>().find("signal 9") != std::string::npos);
  CHECK_FALSE(fs::exists(out / "runs" / long_id / "forces.json"));
  // Its staging folder (.<id>.partial-<pid>, which the killed run could not remove) is gone.
  CHECK(hiddenInRuns(out) == "");
  for (const auto& r : m1["runs"])
    if (r["id"] != long_id) CHECK(r["status"] == "ok");  // the other run is unaffected

  const CommandResult r2 = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\" --resume", dir);
  CHECK_MESSAGE(r2.code == 0, r2.err);
  CHECK(r2.err.find("1 runs already complete") != std::string::npos);
  const json m2 = readJson(out / "manifest.json");
  CHECK((*runById(m2, long_id))["status"] == "ok");
  CHECK(fs::exists(out / "runs" / long_id / "forces.json"));
  removeScratch(dir);
}

TEST_CASE("batch: a run over its timeout leaves no staging folder, and the progress line counts it as timed out") {
  // The killed run cannot remove its own staging folder (.<id>.partial-<pid>, tens of MB): it
  // stayed in runs/, although a failed run leaves no partial outputs; the progress line said
  // "1 failed" where the final line said "0 failed, 1 timed out".
  const fs::path dir = scratchDir("batch_timeout");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "timeout_s": 1.5,
      "runs": [{"duration": 0.1}, {"duration": 100, "dt": 0.0005, "grid.dx": 0.05}]})");
  const fs::path out = dir / "out";
  const CommandResult r = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\"", dir);
  CHECK_MESSAGE(r.code == 1, r.err);
  const json m = readJson(out / "manifest.json");
  REQUIRE(m["runs"].size() == 2);
  CHECK(m["runs"][0]["status"] == "ok");
  CHECK(m["runs"][1]["status"] == "timeout");
  CHECK(hiddenInRuns(out) == "");
  CHECK_FALSE(fs::exists(out / "runs" / m["runs"][1]["id"].get<std::string>() / "worker.pid"));
  // The last progress line and the final line give the same counts.
  CHECK_MESSAGE(r.err.find("batch: 1 ok, 0 failed, 1 timed out, 0 left (0 running)") != std::string::npos, r.err);
  CHECK_MESSAGE(r.err.find("batch: 1 ok, 0 failed, 1 timed out, 0 not run") != std::string::npos, r.err);
  CHECK_MESSAGE(r.err.find("1 failed") == std::string::npos, r.err);

  // The same run as a Slurm array task's body (`batch task`, its own timeout): no staging left.
  const fs::path sl = dir / "slurm_out";
  const CommandResult dry = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + sl.string() +
                                            "\" --slurm --dry-run --max-array-size 10 --quiet",
                                        dir);
  REQUIRE_MESSAGE(dry.code == 0, dry.err);
  const CommandResult task = runTerracut("batch task \"" + sl.string() + "\" --task 1 --timeout 1.5", dir);
  CHECK_MESSAGE(task.code == 1, task.err);
  CHECK(readJson(sl / "runs" / m["runs"][1]["id"].get<std::string>() / "batch_run.json")["status"] == "timeout");
  CHECK(hiddenInRuns(sl) == "");
  removeScratch(dir);
}

TEST_CASE("batch: SIGINT stops cleanly: finished runs complete, none started after, --resume does the rest") {
  const fs::path dir = scratchDir("batch_sigint");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  // One short run, then long ones: the stop arrives while a long one runs.
  writeText(dir / "plan.json", json::parse(R"({"scene": "scene.json",
      "runs": [{"duration": 0.1}, {"duration": 2.0, "dt": 0.002, "grid.dx": 0.05},
               {"duration": 2.0, "dt": 0.002, "grid.dx": 0.05, "soil.c": 1}, {"duration": 0.2}]})").dump(2));
  const fs::path out = dir / "out";
  const pid_t pid = spawnBatch(dir / "plan.json", out, {"--jobs", "1"});
  REQUIRE(pid > 0);
  // Wait until the short run is done and the first long one is running, then Ctrl-C.
  std::string short_id, long_id;
  REQUIRE(waitFor([&] { return fs::exists(out / "batch.json"); }, 60));
  const json batch = readJson(out / "batch.json");
  short_id = batch["runs"][0]["id"];
  long_id = batch["runs"][1]["id"];
  REQUIRE(waitFor([&] { return fs::exists(out / "runs" / long_id / "worker.pid"); }, 60));
  REQUIRE(::kill(pid, SIGINT) == 0);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);
  const json m = readJson(out / "manifest.json");
  CHECK(m["runs"][0]["status"] == "ok");                  // finished before the stop: complete
  CHECK(fs::exists(out / "runs" / short_id / "forces.json"));
  for (size_t i = 1; i < 4; ++i) CHECK(m["runs"][i]["status"] == "pending");  // stopped or never started
  CHECK_FALSE(fs::exists(out / "runs" / batch["runs"][3]["id"].get<std::string>()));
  const CommandResult r = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\" --jobs 2 --resume", dir);
  CHECK_MESSAGE(r.code == 0, r.err);
  CHECK(r.err.find("1 runs already complete") != std::string::npos);
  for (const auto& x : readJson(out / "manifest.json")["runs"]) CHECK(x["status"] == "ok");
  removeScratch(dir);
}

TEST_CASE("batch: SIGHUP (the terminal closed) stops it as SIGTERM does, leaving no orphan run, under nohup it runs on") {
  // The batch died of the hang-up (exit 129, no manifest) and its runs, each in a process group
  // of its own that the hang-up does not reach, went on as orphans writing outputs without
  // records into runs/.
  const fs::path dir = scratchDir("batch_sighup");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", json::parse(R"({"scene": "scene.json",
      "runs": [{"duration": 0.1}, {"duration": 100, "dt": 0.0005, "grid.dx": 0.05}]})").dump(2));
  const fs::path out = dir / "out";
  const pid_t pid = spawnBatch(dir / "plan.json", out);
  REQUIRE(pid > 0);
  REQUIRE(waitFor([&] { return fs::exists(out / "batch.json"); }, 60));
  const std::string long_id = readJson(out / "batch.json")["runs"][1]["id"];
  const fs::path pidfile = out / "runs" / long_id / "worker.pid";
  REQUIRE(waitFor([&] { return fs::exists(pidfile) && !readText(pidfile).empty(); }, 60));
  const pid_t run = std::stoi(readText(pidfile));
  stopAndCheck(pid, SIGHUP, run, "batch");
  CHECK(hiddenInRuns(out) == "");
  REQUIRE(fs::exists(out / "manifest.json"));
  CHECK(readJson(out / "manifest.json")["runs"][1]["status"] == "pending");
  // nohup: the hang-up stays ignored, and the batch runs to its end.
  const fs::path out2 = dir / "out_nohup";
  writeText(dir / "nohup.json",
            json::parse(R"({"scene": "scene.json", "runs": [{"duration": 3, "dt": 0.0005, "grid.dx": 0.05}]})").dump(2));
  // nohup: SIGHUP ignored before the exec, as nohup does.
  const pid_t pid2 = spawnBatch(dir / "nohup.json", out2, {}, true);
  REQUIRE(pid2 > 0);
  REQUIRE(waitFor([&] { return fs::exists(out2 / "batch.json"); }, 60));
  const std::string id2 = readJson(out2 / "batch.json")["runs"][0]["id"];
  (void)waitFor([&] { return fs::exists(out2 / "runs" / id2 / "worker.pid"); }, 60);
  REQUIRE(::kill(pid2, SIGHUP) == 0);
  int status = 0;
  REQUIRE(::waitpid(pid2, &status, 0) == pid2);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(readJson(out2 / "manifest.json")["runs"][0]["status"] == "ok");
  removeScratch(dir);
}

TEST_CASE("batch and study: a second one on a DIR that a batch is running in is refused with exit 2, touching nothing") {
  // Two batches on one DIR (a --resume started while the first still ran) both ran every
  // run: the second removed the first's running run folders and rewrote batch.json under it.
  const fs::path dir = scratchDir("batch_lock");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", json::parse(R"({"scene": "scene.json",
      "runs": [{"duration": 100, "dt": 0.0005, "grid.dx": 0.05}]})").dump(2));
  writeText(dir / "short.json", json::parse(R"({"scene": "scene.json", "runs": [{"duration": 0.1}],
      "reference": {"run": {"duration": 0.1, "cutting.slice_width": 0.2}}})").dump(2));
  const fs::path out = dir / "out";
  const pid_t pid = spawnBatch(dir / "plan.json", out);
  REQUIRE(pid > 0);
  REQUIRE(waitFor([&] { return fs::exists(out / "batch.json"); }, 60));
  const std::string batch_json = readText(out / "batch.json");
  const std::string id = readJson(out / "batch.json")["runs"][0]["id"];
  const fs::path pidfile = out / "runs" / id / "worker.pid";
  REQUIRE(waitFor([&] { return fs::exists(pidfile) && !readText(pidfile).empty(); }, 60));
  const std::string worker = readText(pidfile);
  const std::string o = " --out \"" + out.string() + "\" --quiet";
  for (const std::string& cmd : {"batch \"" + (dir / "plan.json").string() + "\"" + o + " --resume",
                                 "batch \"" + (dir / "short.json").string() + "\"" + o,
                                 "study \"" + (dir / "short.json").string() + "\"" + o}) {
    const CommandResult r = runTerracut(cmd, dir);
    CHECK_MESSAGE(r.code == 2, cmd << ": " << r.err);
    CHECK_MESSAGE(r.err.find("is in use by another terracut batch or study") != std::string::npos, r.err);
  }
  CHECK(readText(out / "batch.json") == batch_json);  // the running batch's plan, untouched
  CHECK(fs::exists(pidfile));                         // and its running run's folder
  if (fs::exists(pidfile)) CHECK(readText(pidfile) == worker);
  REQUIRE(::kill(pid, SIGTERM) == 0);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  // The lock ends with the batch: a study there now runs.
  const CommandResult after = runTerracut("study \"" + (dir / "short.json").string() + "\"" + o + " --no-figures", dir);
  CHECK_MESSAGE(after.code == 0, after.err);
  removeScratch(dir);
}

TEST_CASE("batch and study: a DIR whose earlier --slurm array squeue still lists is refused with exit 2, touching nothing") {
  // The array's tasks take no lock (they start later, on other nodes): a batch on their DIR
  // rewrote batch.json under them until 2026-12-25. A stand-in squeue on PATH answers for job
  // 4242 as a cluster would: its pending tasks, nothing once it has ended, exit 1 once it is
  // unknown.
  const fs::path dir = scratchDir("batch_slurm_lock");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "runs": [{"soil.c": 1}, {"soil.c": 2}]})");
  writeText(dir / "short.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "runs": [{"soil.c": 1}],
      "reference": {"run": {"soil.c": 2}}, "metrics": ["normal_rms"]})");
  const fs::path sl = dir / "sl";
  (void)slurmDryRun(dir, sl);
  writeText(sl / "slurm" / "job_id", "4242\n");  // as `batch --slurm` records a submission
  const std::string batch_json = readText(sl / "batch.json");
  const fs::path bin = dir / "bin";
  fs::create_directories(bin);
  auto fakeSqueue = [&](const std::string& body) {
    writeText(bin / "squeue", "#!/bin/sh\n" + body + "\n");
    fs::permissions(bin / "squeue", fs::perms::owner_all);
  };
  const std::string old_path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", (bin.string() + ":" + old_path).c_str(), 1);
  fakeSqueue(R"(case "$*" in *"-j 4242 "*) echo "4242_[0-1]";; esac)");
  const std::string o = " --out \"" + sl.string() + "\" --quiet";
  for (const std::string& cmd : {"batch \"" + (dir / "plan.json").string() + "\"" + o + " --resume",
                                 "batch \"" + (dir / "plan.json").string() + "\"" + o + " --slurm --dry-run",
                                 "study \"" + (dir / "short.json").string() + "\"" + o}) {
    const CommandResult r = runTerracut(cmd, dir);
    CHECK_MESSAGE(r.code == 2, cmd << ": " << r.err);
    CHECK_MESSAGE(r.err.find("is in use by Slurm job 4242") != std::string::npos, r.err);
    CHECK_MESSAGE(r.err.find("scancel 4242") != std::string::npos, r.err);
  }
  CHECK(readText(sl / "batch.json") == batch_json);
  // A report of what has finished so far is not refused by the lock.
  const CommandResult report = runTerracut("study \"" + (dir / "short.json").string() + "\"" + o + " --report-only --no-figures", dir);
  CHECK_MESSAGE(report.err.find("in use") == std::string::npos, report.err);
  // The job ended (squeue lists nothing), or squeue no longer knows it (exit 1): the folder is free.
  fakeSqueue("exit 0");
  const CommandResult ended = runTerracut("batch \"" + (dir / "plan.json").string() + "\"" + o, dir);
  CHECK_MESSAGE(ended.code == 0, ended.err);
  writeText(sl / "slurm" / "job_id", "4242\n");
  fakeSqueue("echo 'slurm_load_jobs error: Invalid job id specified' >&2; exit 1");
  const CommandResult unknown = runTerracut("batch \"" + (dir / "plan.json").string() + "\"" + o + " --resume", dir);
  CHECK_MESSAGE(unknown.code == 0, unknown.err);
  ::setenv("PATH", old_path.c_str(), 1);
  removeScratch(dir);
}

TEST_CASE("batch task: a task whose runs are all invalid exits 1, as the local pool does") {
  // It exited 0 until 2026-12-25: Slurm marked the task COMPLETED although none of its runs ran.
  const fs::path dir = scratchDir("batch_task_invalid");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "runs": [{"soil.no_such_key": 1}, {"duration": 0.04}]})");
  const fs::path sl = dir / "sl";
  const json batch = slurmDryRun(dir, sl, 10);  // a task per run
  REQUIRE(batch["runs"].size() == 2);
  REQUIRE_FALSE(batch["runs"][0]["valid"].get<bool>());
  const CommandResult bad = runTerracut("batch task \"" + sl.string() + "\" --task 0", dir);
  CHECK_MESSAGE(bad.code == 1, bad.err);
  CHECK_MESSAGE(bad.err.find("batch task 0: invalid, not run: run ") != std::string::npos, bad.err);
  const CommandResult good = runTerracut("batch task \"" + sl.string() + "\" --task 1", dir);
  CHECK_MESSAGE(good.code == 0, good.err);
  // The local pool on the same plan: exit 1 for the invalid run.
  CHECK(runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + (dir / "local").string() + "\" --quiet", dir).code == 1);
  removeScratch(dir);
}

TEST_CASE("batch task: SIGTERM to the task alone stops its running run too, leaving no orphan, staging or record") {
  // A Slurm time limit or scancel signals the task; where the cluster tracks a step's
  // processes by process group (proctrack/pgid), or a user kills the task's pid, the signal
  // does not reach the run, which runs in a group of its own. The task died of the SIGTERM and
  // the run went on as an orphan, writing into runs/ after the task had ended.
  const fs::path dir = scratchDir("batch_task_sigterm");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", json::parse(R"({"scene": "scene.json",
      "runs": [{"duration": 0.1}, {"duration": 100, "dt": 0.0005, "grid.dx": 0.05}, {"duration": 0.2}]})").dump(2));
  const fs::path sl = dir / "slurm_out";
  const json batch = slurmDryRun(dir, sl);  // one task of the three runs
  const std::string first = batch["runs"][0]["id"], long_id = batch["runs"][1]["id"], last = batch["runs"][2]["id"];
  const pid_t task = ::fork();
  REQUIRE(task >= 0);
  if (task == 0) {
    const std::string d = sl.string();
    ::execl(TERRACUT_BINARY, TERRACUT_BINARY, "batch", "task", d.c_str(), "--task", "0", static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  const fs::path pidfile = sl / "runs" / long_id / "worker.pid";
  REQUIRE(waitFor([&] { return fs::exists(pidfile) && !readText(pidfile).empty(); }, 60));
  const pid_t run = std::stoi(readText(pidfile));
  REQUIRE(waitFor([&] { return fs::exists(sl / "runs" / ("." + long_id + ".partial-" + std::to_string(run))); }, 60));
  // The run ends with the task (its child, reaped: no such process).
  stopAndCheck(task, SIGTERM, run, "task");
  CHECK(hiddenInRuns(sl) == "");
  CHECK(fs::exists(sl / "runs" / first / "batch_run.json"));  // finished before: complete
  CHECK_FALSE(fs::exists(sl / "runs" / long_id / "batch_run.json"));  // stopped: no record
  CHECK_FALSE(fs::exists(sl / "runs" / long_id / "forces.json"));
  CHECK_FALSE(fs::exists(sl / "runs" / last / "batch_run.json"));  // never started
  removeScratch(dir);
}

TEST_CASE("batch: the same plan through --slurm --wait on a local Slurm gives the local pool's bytes") {
  const fs::path dir = scratchDir("batch_slurm");
  const fs::path plan = writePlan(dir);
  const fs::path sl = dir / "slurm_cluster";
  const std::string script = std::string(TERRACUT_SOURCE_DIR) + "/tools/local_slurm.sh";
  const int st = std::system(("\"" + script + "\" start \"" + sl.string() + "\" >\"" + (dir / "slurm_env").string() +
                              "\" 2>\"" + (dir / "slurm_err").string() + "\"").c_str());
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
    const std::string why = fs::exists(dir / "slurm_err") ? readText(dir / "slurm_err") : "";
    removeScratch(dir);
    // Skipped, never passed: ctest counts exit 77 as "skipped" (SKIP_RETURN_CODE).
    std::fprintf(stderr, "SKIPPED: a local Slurm cannot start here: %s\n", why.c_str());
    std::fflush(stderr);
    std::_Exit(77);
  }
  struct Stop {
    std::string cmd;
    ~Stop() { (void)!std::system(cmd.c_str()); }
  } stop{"\"" + script + "\" stop \"" + sl.string() + "\" 2>/dev/null"};
  ::setenv("SLURM_CONF", (sl / "slurm.conf").string().c_str(), 1);

  // The Slurm batch's folder has a quote, spaces and a percent sign in its name: sbatch splits
  // an #SBATCH directive at spaces, reads quotes and replaces %-sequences in file names.
  const fs::path local = dir / "local", viaslurm = dir / "it's 50% slurm";
  const CommandResult r1 = runTerracut("batch \"" + plan.string() + "\" --out \"" + local.string() + "\" --jobs 2 --quiet", dir);
  CHECK(r1.code == 1);
  const CommandResult r2 = runTerracut("batch \"" + plan.string() + "\" --out \"" + viaslurm.string() +
                                           "\" --slurm --wait --time 00:05:00 --mem 500M --max-parallel 2",
                                       dir);
  CHECK_MESSAGE(r2.code == 1, r2.err);  // the bad run fails there too
  const std::string sbatch = readText(viaslurm / "slurm" / "batch.sbatch");
  CHECK(sbatch.find("#SBATCH --array=0-3%2") != std::string::npos);
  CHECK(sbatch.find("#SBATCH --time=00:05:00") != std::string::npos);
  int task_logs = 0;  // task_<job>_<index>.log, in the folder itself (%A and %a replaced, 50% not)
  for (const auto& e : fs::directory_iterator(viaslurm / "slurm"))
    task_logs += e.path().filename().string().rfind("task_", 0) == 0 && e.path().extension() == ".log";
  CHECK(task_logs == 4);
  const json ml = readJson(local / "manifest.json"), ms = readJson(viaslurm / "manifest.json");
  checkFirstManifest(ms, viaslurm);
  CHECK(stripTimings(ms) == stripTimings(ml));
  for (const auto& r : ms["runs"]) {
    if (r["status"] != "ok") continue;
    CHECK(r.contains("slurm"));
    CHECK_FALSE(r["slurm"]["job_id"].get<std::string>().empty());
    const std::string id = r["id"];
    CHECK(readText(viaslurm / "runs" / id / "forces.json") == readText(local / "runs" / id / "forces.json"));
  }
  // collect rebuilds the same manifest from the run folders.
  const CommandResult r3 = runTerracut("batch collect \"" + viaslurm.string() + "\"", dir);
  CHECK(r3.code == 1);
  CHECK(readJson(viaslurm / "manifest.json") == ms);
  ::unsetenv("SLURM_CONF");
  (void)!std::system(stop.cmd.c_str());  // stop the daemons before their folder goes
  stop.cmd = "true";
  removeScratch(dir);
}

TEST_CASE("batch: a 10,000-run Slurm dry run is one array of several runs per task and one manifest") {
  const fs::path dir = scratchDir("batch_dry");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  json axis_a = json::array(), axis_b = json::array();
  for (int i = 0; i < 100; ++i) {
    axis_a.push_back(0.05 + 0.001 * i);
    axis_b.push_back(20.0 + 0.1 * i);
  }
  writeText(dir / "plan.json", json({{"scene", "scene.json"},
                                     {"product", {{"cutting.slice_width", axis_a}, {"soil.phi_deg", axis_b}}}})
                                   .dump());
  const fs::path out = dir / "out";
  const CommandResult r = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() +
                                          "\" --slurm --dry-run --max-array-size 1001",
                                      dir);
  CHECK_MESSAGE(r.code == 0, r.err);
  CHECK(readText(out / "slurm" / "batch.sbatch").find("#SBATCH --array=0-999\n") != std::string::npos);
  const json layout = readJson(out / "slurm" / "layout.json");
  CHECK(layout["runs_per_task"] == 10);
  const json m = readJson(out / "manifest.json");
  CHECK(m["runs"].size() == 10000);
  int pending = 0;
  for (const auto& x : m["runs"]) pending += x["status"] == "pending";
  CHECK(pending == 10000);
  CHECK(!fs::exists(out / "runs" / m["runs"][0]["id"].get<std::string>()));  // nothing ran
  removeScratch(dir);
}

TEST_CASE("batch: a run folder the file system refuses fails the batch without leaving its running runs as orphans") {
  // On a full disk the pool threw at the next record, run folder or worker.pid it could not
  // write, and the runs it had started went on as orphans, writing into runs/ without records
  // (a run whose worker.pid failed too). Here a run id longer than a file name may be
  // (ENAMETOOLONG) stands for the refused write, and `sh -c "sleep 60; ..."` for a long run.
  // The SIGTERM reaches the run right after its fork: until spawn() blocked the stop signals
  // across the fork, the child could still hold the batch's handler then, lose the signal and
  // sleep its 60 s (it did under ctest), leaving `finished` behind.
  const fs::path dir = scratchDir("batch_pool_throw");
  const fs::path finished = dir / "finished";
  const std::string long_id = "r" + std::string(300, 'x');
  json runs = json::array();
  for (const std::string& id : {std::string("rsleep"), long_id})
    runs.push_back({{"index", runs.size()}, {"id", id}, {"valid", true}, {"scene_hash", "h"},
                    {"args", {"-c", "sleep 60; echo done > '" + finished.string() + "'"}}});
  const json batch = {{"plan", json::object()}, {"plan_path", ""}, {"binary", "/bin/sh"}, {"binary_hash", "b"},
                      {"timeout_s", 0}, {"runs", runs}};
  writeText(dir / "batch.json", batch.dump());
  fs::create_directories(dir / "runs");
  terracut::batch::PoolOptions po;
  po.jobs = 2;
  po.progress = false;
  CHECK_THROWS(terracut::batch::runLocal(dir, po));
  const fs::path pidfile = dir / "runs" / "rsleep" / "worker.pid";
  // The sleeping run was started first; it was stopped, reaped and its worker.pid removed.
  CHECK_FALSE(fs::exists(pidfile));
  if (fs::exists(pidfile)) {
    const pid_t run = std::stoi(readText(pidfile));
    int status = 0;
    const bool orphan = ::waitpid(run, &status, WNOHANG) == 0;  // still running, not reaped
    CHECK_FALSE_MESSAGE(orphan, "run " << run << " still runs after the batch failed");
    if (orphan) {
      ::kill(-run, SIGKILL);
      ::waitpid(run, &status, 0);
    }
  }
  CHECK_FALSE(fs::exists(dir / "runs" / "rsleep" / "batch_run.json"));
  CHECK_FALSE_MESSAGE(fs::exists(finished), "the run lost its SIGTERM and slept to its end");
  removeScratch(dir);
}

TEST_CASE("batch: a second SIGINT kills the runs the first one is still waiting for") {
  // A run reaches its stop only at its next step (a large asset loading, a long step): the
  // batch waited for it whatever the user pressed; a second Ctrl-C kills `terracut run`
  // itself, and now the batch's runs. `sh -c "trap '' TERM; sleep 60; ..."` stands for a run
  // that does not stop at SIGTERM (the ignored signal is inherited by its sleep). No clock
  // decides: a batch that waited for the run's end leaves `finished` behind (after 60 s), and
  // one that returned without killing it leaves the process alive.
  const fs::path dir = scratchDir("batch_second_sigint");
  const fs::path finished = dir / "finished";
  json runs = json::array();
  runs.push_back({{"index", 0}, {"id", "rslow"}, {"valid", true}, {"scene_hash", "h"},
                  {"args", {"-c", "trap '' TERM; sleep 60; echo done > '" + finished.string() + "'"}}});
  writeText(dir / "batch.json", json({{"plan", json::object()}, {"plan_path", ""}, {"binary", "/bin/sh"},
                                      {"binary_hash", "b"}, {"timeout_s", 0}, {"runs", runs}})
                                    .dump());
  fs::create_directories(dir / "runs");
  const fs::path pidfile = dir / "runs" / "rslow" / "worker.pid";
  std::atomic<long> run_pid{0};
  std::thread ctrl_c([&] {
    if (!waitFor([&] { return fs::exists(pidfile) && !readText(pidfile).empty(); }, 20)) return;
    run_pid = std::atol(readText(pidfile).c_str());  // written whole (writeTextAtomic)
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ::kill(::getpid(), SIGINT);  // the pool's handler is installed: it only sets its flag
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ::kill(::getpid(), SIGINT);
  });
  terracut::batch::PoolOptions po;
  po.progress = false;
  const auto t0 = std::chrono::steady_clock::now();
  const terracut::batch::PoolResult r = terracut::batch::runLocal(dir, po);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ctrl_c.join();
  MESSAGE("the batch returned after " << took << " s");  // a figure for the log, not a check
  CHECK(r.stopped);
  CHECK(r.not_run == 1);
  REQUIRE(run_pid.load() > 0);
  errno = 0;
  CHECK_MESSAGE((::kill(pid_t(run_pid.load()), 0) == -1 && errno == ESRCH), "the run " << run_pid.load() << " still lives");
  CHECK_FALSE_MESSAGE(fs::exists(finished), "the batch waited for the run's end");
  CHECK_FALSE(fs::exists(pidfile));
  CHECK_FALSE(fs::exists(dir / "runs" / "rslow" / "batch_run.json"));
  removeScratch(dir);
}

TEST_CASE("batch collect: where the manifest cannot be written it still reports the runs, then exits 1") {
  // A read-only archive of a batch (here manifest.json is a folder, which no write replaces):
  // collect printed only the write's error, nothing of its runs.
  const fs::path dir = scratchDir("batch_collect_unwritable");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "runs": [{"soil.phi_deg": 30}]})");
  const fs::path out = dir / "out";
  const CommandResult b = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + out.string() + "\" --quiet", dir);
  REQUIRE_MESSAGE(b.code == 0, b.err);
  fs::remove(out / "manifest.json");
  fs::create_directory(out / "manifest.json");
  const CommandResult r = runTerracut("batch collect \"" + out.string() + "\"", dir);
  CHECK(r.code == 1);
  CHECK_MESSAGE(r.err.find("batch: 1 ok, 0 failed, 0 timed out, 0 not run; manifest " + (out / "manifest.json").string() +
                           " not written") != std::string::npos,
                r.err);
  CHECK_MESSAGE(r.err.find("manifest.json: Is a directory") != std::string::npos, r.err);
  removeScratch(dir);
}

TEST_CASE("batch task: a folder not prepared for Slurm, or a task outside the array, is bad usage: exit 2") {
  // Both exited 1 (a runtime failure), the first with "cannot read DIR/slurm/layout.json".
  const fs::path dir = scratchDir("batch_task_usage");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "runs": [{"soil.phi_deg": 30}, {"soil.phi_deg": 31}, {"soil.phi_deg": 32}]})");
  const std::string plan = "\"" + (dir / "plan.json").string() + "\"";
  const CommandResult local = runTerracut("batch " + plan + " --out \"" + (dir / "local").string() + "\" --quiet", dir);
  REQUIRE_MESSAGE(local.code == 0, local.err);
  const CommandResult r = runTerracut("batch task \"" + (dir / "local").string() + "\" --task 0", dir);
  CHECK_MESSAGE(r.code == 2, r.err);
  CHECK_MESSAGE(r.err.find("not prepared for Slurm") != std::string::npos, r.err);
  const CommandResult dry = runTerracut("batch " + plan + " --out \"" + (dir / "sl").string() +
                                            "\" --slurm --dry-run --max-array-size 2 --quiet",
                                        dir);
  REQUIRE_MESSAGE(dry.code == 0, dry.err);  // 3 runs, 2 per task: tasks 0 and 1
  for (const char* t : {"2", "-1", "1000000000"}) {
    const CommandResult o = runTerracut("batch task \"" + (dir / "sl").string() + "\" --task " + t, dir);
    CHECK_MESSAGE(o.code == 2, t << ": " << o.err);
    CHECK_MESSAGE(o.err.find("--task " + std::string(t) + " is outside the array: 3 runs, 2 per task, so tasks 0 to 1") !=
                      std::string::npos,
                  o.err);
  }
  CHECK_FALSE(fs::exists(dir / "sl" / "runs" / readJson(dir / "sl" / "batch.json")["runs"][0]["id"].get<std::string>()));
  const CommandResult last = runTerracut("batch task \"" + (dir / "sl").string() + "\" --task 1", dir);
  CHECK_MESSAGE(last.code == 0, last.err);
  removeScratch(dir);
}

TEST_CASE("batch task: its log (stderr, the task's Slurm log) says what became of each of its runs") {
  // The task printed nothing: its Slurm log was empty, also when a run had failed and the
  // task exited 1.
  const fs::path dir = scratchDir("batch_task_log");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "runs": [{"soil.phi_deg": 30}, {"soil.no_such_key": 1}, {"duration": 100, "dt": 0.0005, "grid.dx": 0.05}]})");
  const fs::path sl = dir / "sl";
  const json batch = slurmDryRun(dir, sl);  // one task of the three runs
  const std::string ok = batch["runs"][0]["id"], bad = batch["runs"][1]["id"], slow = batch["runs"][2]["id"];
  const std::string task = "batch task \"" + sl.string() + "\" --task 0 --timeout 0.3";
  const CommandResult r = runTerracut(task, dir);
  CHECK(r.code == 1);
  CHECK_MESSAGE(r.err.find("batch task 0: run " + ok + " ok in ") != std::string::npos, r.err);
  CHECK_MESSAGE(r.err.find("batch task 0: invalid, not run: run " + bad + " ") != std::string::npos, r.err);
  CHECK_MESSAGE(r.err.find("soil.no_such_key") != std::string::npos, r.err);
  CHECK_MESSAGE(r.err.find("batch task 0: run " + slow + " timeout in ") != std::string::npos, r.err);
  CHECK_MESSAGE(r.err.find(": timed out after ") != std::string::npos, r.err);
  const CommandResult again = runTerracut(task + " --resume", dir);
  CHECK_MESSAGE(again.err.find("batch task 0: run " + ok + " already complete (resume)") != std::string::npos, again.err);
  removeScratch(dir);
}

TEST_CASE("batch --slurm: a value with a line break or another control character is refused, naming the key or flag") {
  // A line break in slurm.time used to reach batch.sbatch verbatim: the rest of the value became
  // a command line of the script (run on the node), and sbatch ignored the #SBATCH lines after it.
  const fs::path dir = scratchDir("batch_slurm_control");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  const fs::path out = dir / "bs";
  const std::string dry = "\" --out \"" + out.string() + "\" --slurm --dry-run --max-array-size 10";
  struct Case {
    const char* slurm;  // the plan's "slurm" object
    const char* key;    // what the message must name
    const char* what;
  };
  for (const Case& c : {Case{R"({"time": "00:30:00\ntouch INJECTED", "mem": "4G", "partition": "short"})",
                             "plan.slurm.time", "line break"},
                        Case{R"({"mem": "4G\r"})", "plan.slurm.mem", "carriage return"},
                        Case{R"({"partition": "short\u0000x"})", "plan.slurm.partition", "NUL"},
                        Case{R"({"partition": "a\tb"})", "plan.slurm.partition", "tab"},
                        Case{R"({"extra": ["--qos=low", "--account=soil\ntouch INJECTED"]})", "plan.slurm.extra[1]",
                             "line break"},
                        Case{R"({"extra": ["--qos=\u001b[31m"]})", "plan.slurm.extra[0]", "0x1B"}}) {
    writeText(dir / "plan.json", std::string(R"({"scene": "scene.json", "runs": [{"soil.phi_deg": 30}], "slurm": )") +
                                     c.slurm + "}");
    const CommandResult r = runTerracut("batch \"" + (dir / "plan.json").string() + dry, dir);
    CHECK_MESSAGE(r.code == 2, c.slurm << ": " << r.err);
    CHECK_MESSAGE(r.err.find(c.key) != std::string::npos, r.err);
    CHECK_MESSAGE(r.err.find(c.what) != std::string::npos, r.err);
    CHECK(r.err.find("INJECTED\n") == std::string::npos);  // the value is quoted, its line break escaped
    CHECK_FALSE(fs::exists(out));
  }
  // The same through the flags (and --sbatch): the plan itself is clean.
  writeText(dir / "plan.json", R"({"scene": "scene.json", "runs": [{"soil.phi_deg": 30}]})");
  for (const char* flag : {"--time", "--mem", "--partition", "--sbatch"}) {
    const CommandResult r = runTerracut("batch \"" + (dir / "plan.json").string() + dry + " " + flag +
                                            " \"$(printf 'x\\ntouch INJECTED')\"",
                                        dir);
    CHECK_MESSAGE(r.code == 2, flag << ": " << r.err);
    CHECK_MESSAGE(r.err.find(std::string(flag) + ": ") != std::string::npos, r.err);
    CHECK_MESSAGE(r.err.find("line break") != std::string::npos, r.err);
    CHECK_FALSE(fs::exists(out));
  }
  // Clean values still make the script, every #SBATCH line before the first command.
  const CommandResult ok = runTerracut("batch \"" + (dir / "plan.json").string() + dry +
                                           " --time 00:30:00 --partition short --sbatch --qos=low",
                                       dir);
  CHECK_MESSAGE(ok.code == 0, ok.err);
  const std::string script = readText(out / "slurm" / "batch.sbatch");
  CHECK(script.find("#SBATCH --time=00:30:00\n#SBATCH --mem=2G\n#SBATCH --partition=short\n") != std::string::npos);
  CHECK(script.find("#SBATCH --qos=low\n") < script.find("\nset -e\n"));
  removeScratch(dir);
}

TEST_CASE("batch --slurm: --max-parallel and --max-array-size outside [0 or 1, 4000001] exit 2, naming the flag") {
  // --max-parallel -5 was ignored without a word (no limit), and a value beyond an int read
  // "Could not convert"; --max-array-size 0 failed at the layout with exit 1.
  const fs::path dir = scratchDir("batch_max_parallel");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "runs": [{"soil.phi_deg": 30}]})");
  const std::string dry = "batch \"" + (dir / "plan.json").string() + "\" --out \"" + (dir / "bs").string() +
                          "\" --slurm --dry-run --quiet ";
  for (const char* flags : {"--max-parallel -5", "--max-parallel 4000002", "--max-parallel 4294967297",
                            "--max-parallel 10 --max-array-size 0", "--max-array-size 4000002"}) {
    const CommandResult r = runTerracut(dry + flags, dir);
    CHECK_MESSAGE(r.code == 2, flags << ": " << r.err);
    const std::string flag = std::string(flags).find("array") != std::string::npos ? "--max-array-size" : "--max-parallel";
    CHECK_MESSAGE(r.err.find(flag + ": ") != std::string::npos, r.err);
    CHECK_MESSAGE(r.err.find("4000001") != std::string::npos, r.err);
    CHECK_FALSE(fs::exists(dir / "bs"));
  }
  const CommandResult ok = runTerracut(dry + "--max-parallel 4000001 --max-array-size 10", dir);
  CHECK_MESSAGE(ok.code == 0, ok.err);
  CHECK(readText(dir / "bs" / "slurm" / "batch.sbatch").find("#SBATCH --array=0-0%4000001\n") != std::string::npos);
  removeScratch(dir);
}

TEST_CASE("integer flags (--jobs, --threads): a value that is no integer is named as such, exit 2") {
  // CLI11's Range said "--jobs: Value abc not in range 1 to 1024" for a value that is no number.
  const fs::path dir = scratchDir("integer_flags");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "runs": [{"soil.phi_deg": 30}]})");
  const std::string plan = "\"" + (dir / "plan.json").string() + "\" --out \"" + (dir / "o").string() + "\" --quiet ";
  const std::string scene = "\"" + (dir / "scene.json").string() + "\" --out \"" + (dir / "o").string() + "\" --quiet ";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"batch " + plan + "--jobs abc", "--jobs: 'abc' is not an integer in [1, 1024]"},
      {"batch " + plan + "--jobs 1.5", "--jobs: '1.5' is not an integer in [1, 1024]"},
      {"batch " + plan + "--jobs 0", "--jobs: '0' is not an integer in [1, 1024]"},
      {"study " + plan + "--jobs 2x", "--jobs: '2x' is not an integer in [1, 1024]"},
      {"run " + scene + "--threads two", "--threads: 'two' is not an integer in [1, 2]"},
  };
  for (const auto& [args, message] : cases) {
    const CommandResult r = runTerracut(args, dir);
    CHECK_MESSAGE(r.code == 2, args << ": " << r.err);
    CHECK_MESSAGE(r.err.find(message) != std::string::npos, r.err);
    CHECK_FALSE(fs::exists(dir / "o"));
  }
  removeScratch(dir);
}

TEST_CASE("batch --timeout and batch task --timeout: a finite number >= 0, else exit 2 naming the flag") {
  // CLI11's own parse took -5, nan and inf: a negative or NaN limit was no limit, without a word.
  const fs::path dir = scratchDir("batch_timeout_flag");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "runs": [{"soil.phi_deg": 30}]})");
  const std::string batch = "batch \"" + (dir / "plan.json").string() + "\" --out \"" + (dir / "b").string() + "\" --quiet ";
  for (const char* v : {"-5", "nan", "inf", "1e13"}) {
    CAPTURE(v);
    const CommandResult r = runTerracut(batch + "--timeout " + v, dir);
    CHECK_MESSAGE(r.code == 2, r.err);
    CHECK_MESSAGE(r.err.find("--timeout: ") != std::string::npos, r.err);
    CHECK_FALSE(fs::exists(dir / "b"));
    const CommandResult t = runTerracut("batch task \"" + (dir / "b").string() + "\" --task 0 --timeout " + v, dir);
    CHECK_MESSAGE(t.code == 2, t.err);
    CHECK_MESSAGE(t.err.find("--timeout: ") != std::string::npos, t.err);
  }
  const CommandResult ok = runTerracut(batch + "--timeout 60", dir);
  CHECK_MESSAGE(ok.code == 0, ok.err);
  removeScratch(dir);
}

TEST_CASE("batch: a plan or base scene nested too deep, or a device, is refused before anything runs (exit 2)") {
  // A plan nested 200,000 deep crashed the batch (SIGSEGV in the document's recursive copies),
  // 20,000 deep wrote a 400 MB batch.json; /dev/zero as the plan or its scene was read until
  // std::bad_alloc, and a FIFO blocked until killed.
  const fs::path dir = scratchDir("batch_deep_plan");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  const std::string deep = std::string(100, '[') + std::string(100, ']');
  writeText(dir / "deep_plan.json", R"({"scene": "scene.json", "description": )" + deep + R"(, "runs": [{}]})");
  json deep_scene = tinyCutScene();
  writeText(dir / "deep_scene.json", deep_scene.dump().substr(0, deep_scene.dump().size() - 1) + R"(, "description": )" + deep + "}");
  writeText(dir / "deep_base.json", R"({"scene": "deep_scene.json", "runs": [{}]})");
  writeText(dir / "device_base.json", R"({"scene": "/dev/null", "runs": [{}]})");
  struct Case {
    std::string plan, needle;
  };
  const Case cases[] = {
      {(dir / "deep_plan.json").string(), "nesting deeper than 64 levels"},
      {(dir / "deep_base.json").string(), "nesting deeper than 64 levels"},
      {(dir / "device_base.json").string(), "/dev/null is not a regular file (a device, pipe or socket)"},
      {"/dev/null", "/dev/null is not a regular file (a device, pipe or socket)"},
  };
  for (const Case& c : cases) {
    INFO(c.plan);
    const CommandResult r = runTerracut("batch \"" + c.plan + "\" --out \"" + (dir / "out").string() + "\" --quiet", dir);
    CHECK(r.code == 2);
    CHECK_MESSAGE(r.err.find(c.needle) != std::string::npos, r.err);
    CHECK_FALSE(fs::exists(dir / "out"));
  }
  removeScratch(dir);
}

TEST_CASE("batch and study: --help, and a malformed plan (or a study reference unfit for a run) exits 2 before anything runs") {
  const fs::path dir = scratchDir("batch_help");
  CHECK(runTerracut("batch --help", dir).code == 0);
  CHECK(runTerracut("study --help", dir).code == 0);
  // The help points to the documentation that exists (it named "the README's batch section",
  // which does not), and says when convergence.png is written.
  {
    const std::string help =
        terracut::test::captureCommand(std::string("\"") + TERRACUT_BINARY + "\" batch --help 2>&1").out;
    CHECK_MESSAGE(help.find("docs/batch.md") != std::string::npos, help);
    CHECK(help.find("README") == std::string::npos);
    CHECK(fs::exists(fs::path(TERRACUT_SOURCE_DIR) / "docs" / "batch.md"));
  }
  // A plan whose scene (or the plan itself) is a folder: said so ("not valid JSON ... unexpected
  // end of input" before).
  fs::create_directories(dir / "scenes");
  writeText(dir / "folder_scene.json", R"({"scene": "scenes", "runs": [{"soil.phi_deg": 30}]})");
  const CommandResult fsc = runTerracut("batch \"" + (dir / "folder_scene.json").string() + "\" --out \"" + (dir / "out").string() + "\"", dir);
  CHECK(fsc.code == 2);
  CHECK_MESSAGE(fsc.err.find("plan.scene: ") != std::string::npos, fsc.err);
  CHECK_MESSAGE(fsc.err.find("scenes is a folder, not a scene file") != std::string::npos, fsc.err);
  const CommandResult fpl = runTerracut("batch \"" + (dir / "scenes").string() + "\" --out \"" + (dir / "out").string() + "\"", dir);
  CHECK(fpl.code == 2);
  CHECK_MESSAGE(fpl.err.find("is a folder, not a JSON file") != std::string::npos, fpl.err);
  CHECK_FALSE(fs::exists(dir / "out"));
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "product": {"grid.dx": 0.1}})");
  const CommandResult r = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --out \"" + (dir / "out").string() + "\"", dir);
  CHECK(r.code == 2);
  CHECK(r.err.find("plan.product.grid.dx") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "out"));
  // The Slurm options without --slurm, and a missing --out: exit 2 naming the option, and
  // nothing written (--dry-run alone left batch.json and runs/ behind; --wait, --time and the
  // others were ignored without a word; a missing --out printed the usage only).
  writeText(dir / "good.json", R"({"scene": "scene.json", "product": {"cutting.slice_width": [0.1, 0.2]}})");
  const std::string good = "batch \"" + (dir / "good.json").string() + "\" --out \"" + (dir / "out").string() + "\" ";
  for (const char* option : {"--dry-run", "--wait", "--time 00:10:00", "--mem 1G", "--partition p", "--max-parallel 2",
                             "--sbatch \"--qos=x\"", "--max-array-size 100"}) {
    const CommandResult o = runTerracut(good + option, dir);
    CHECK_MESSAGE(o.code == 2, option << ": " << o.err);
    CHECK_MESSAGE(o.err.find(std::string(option).substr(0, std::string(option).find(' ')) + ": only with --slurm") !=
                      std::string::npos,
                  o.err);
    CHECK_FALSE(fs::exists(dir / "out"));
  }
  const CommandResult no_out = runTerracut("batch \"" + (dir / "good.json").string() + "\"", dir);
  CHECK(no_out.code == 2);
  CHECK_MESSAGE(no_out.err.find("--out is required") != std::string::npos, no_out.err);
  // --report-only runs nothing: with --resume too it was accepted, --resume ignored.
  const CommandResult ro = runTerracut("study \"" + (dir / "good.json").string() + "\" --out \"" + (dir / "out").string() +
                                           "\" --report-only --resume",
                                       dir);
  CHECK(ro.code == 2);
  CHECK_MESSAGE(ro.err.find("--resume excludes --report-only") != std::string::npos, ro.err);
  CHECK_FALSE(fs::exists(dir / "out"));
  const CommandResult unknown = runTerracut("bogus", dir);
  CHECK(unknown.code == 2);
  CHECK_MESSAGE(unknown.err.find("unknown command 'bogus'") != std::string::npos, unknown.err);
  // A study whose analytic reference does not fit one of its runs (a bucket) is refused the
  // same way, before any run starts: exit 2, the run and the reason named, no output folder.
  writeText(dir / "study.json", R"({"scene": "scene.json", "reference": {"analytic": "flat_cut"},
      "runs": [{"grid.dx": 0.1}, {"tool.shape.type": "bucket"}]})");
  const CommandResult s = runTerracut("study \"" + (dir / "study.json").string() + "\" --out \"" + (dir / "out").string() + "\"", dir);
  CHECK(s.code == 2);
  CHECK(s.err.find("plan.reference.analytic") != std::string::npos);
  CHECK(s.err.find("tool.shape.type") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "out"));
  // A reference run that cannot run (an unknown key): refused the same way (every other run
  // ran first, then the study failed with exit 1).
  writeText(dir / "study.json", R"({"scene": "scene.json", "reference": {"run": {"soil.bogus": 1}},
      "runs": [{"grid.dx": 0.1}]})");
  const CommandResult sr = runTerracut("study \"" + (dir / "study.json").string() + "\" --out \"" + (dir / "out").string() + "\"", dir);
  CHECK(sr.code == 2);
  CHECK_MESSAGE(sr.err.find("plan.reference.run: soil.bogus") != std::string::npos, sr.err);
  CHECK_FALSE(fs::exists(dir / "out"));
  // A reference folder that is missing, or whose forces.json is cut short or is not a run's:
  // refused before any run (these failed the report with exit 1 after every run had finished).
  writeText(dir / "study.json", R"({"scene": "scene.json", "reference": {"path": "ref"}, "runs": [{"grid.dx": 0.1}]})");
  const std::string study = "study \"" + (dir / "study.json").string() + "\" --out \"" + (dir / "out").string() + "\"";
  for (const char* forces : {"", "{\"meta\": {}, \"steps\": [", "{\"meta\": {}, \"steps\": [{\"t\": 0.1}]}", "[1, 2]"}) {
    fs::remove_all(dir / "ref");
    if (*forces) {
      fs::create_directories(dir / "ref");
      writeText(dir / "ref" / "forces.json", forces);
    }
    const CommandResult p = runTerracut(study, dir);
    CHECK_MESSAGE(p.code == 2, forces << ": " << p.err);
    CHECK_MESSAGE(p.err.find("plan.reference.path") != std::string::npos, p.err);
    CHECK_MESSAGE(p.err.find("forces.json") != std::string::npos, p.err);
    CHECK_FALSE(fs::exists(dir / "out"));
  }
  // collect of a folder that is not a batch folder, or whose batch.json is not one: exit 2
  // naming the folder or the file (a runtime failure, exit 1, before).
  fs::create_directories(dir / "not_a_batch");
  const CommandResult c1 = runTerracut("batch collect \"" + (dir / "not_a_batch").string() + "\"", dir);
  CHECK(c1.code == 2);
  CHECK(c1.err.find("is not a batch folder") != std::string::npos);
  writeText(dir / "not_a_batch" / "batch.json", R"({"runs": 5})");
  const CommandResult c2 = runTerracut("batch collect \"" + (dir / "not_a_batch").string() + "\"", dir);
  CHECK(c2.code == 2);
  CHECK(c2.err.find("batch.json: not a batch.json") != std::string::npos);
  // A Slurm batch folder with a backslash in its name (which turns off Slurm's %A/%a in the
  // task logs' names): refused, naming --out, before anything is written.
  writeText(dir / "plan.json", R"({"scene": "scene.json", "product": {"grid.dx": [0.1]}})");
  const CommandResult b = runTerracut("batch \"" + (dir / "plan.json").string() + "\" --slurm --dry-run --out \"" +
                                          (dir / "back\\\\slash").string() + "\"", dir);
  CHECK(b.code == 2);
  CHECK(b.err.find("--out") != std::string::npos);
  CHECK(b.err.find("backslash") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "back\\slash"));
  removeScratch(dir);
}

TEST_CASE("batch and study: an --out that is a file, cannot be made or is empty is refused at once with exit 2") {
  // These exited 1 with a raw "filesystem error: cannot create directories ..." (or "cannot
  // make absolute path" for an empty one) where `terracut run` says "exists and is not a folder".
  const fs::path dir = scratchDir("batch_out_path");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "runs": [{"soil.phi_deg": 30}]})");
  writeText(dir / "study.json", R"({"scene": "scene.json", "runs": [{"soil.phi_deg": 30}], "reference": {"run": {}}})");
  writeText(dir / "afile", "mine\n");
  const std::string batch = "batch \"" + (dir / "plan.json").string() + "\" --out ";
  const std::string study = "study \"" + (dir / "study.json").string() + "\" --out ";
  struct Case {
    std::string command, message;
  };
  const std::string file = "\"" + (dir / "afile").string() + "\"";
  const std::string under_file = "\"" + (dir / "afile" / "sub").string() + "\"";
  for (const Case& c : {Case{batch + file, "exists and is not a folder"}, Case{study + file, "exists and is not a folder"},
                        Case{batch + file + " --slurm --dry-run --max-array-size 10", "exists and is not a folder"},
                        Case{batch + under_file, "cannot create the folder"},
                        Case{study + under_file, "cannot create the folder"},
                        Case{batch + "/proc/terracut_nope", "cannot create the folder"},
                        Case{batch + "\"\"", "--out: empty path"}, Case{study + "\"\"", "--out: empty path"},
                        Case{"batch collect \"\"", "batch collect: the folder DIR is an empty path"},
                        Case{"batch task \"\" --task 0", "batch task: the folder DIR is an empty path"}}) {
    const CommandResult r = runTerracut(c.command, dir);
    CHECK_MESSAGE(r.code == 2, c.command << ": " << r.err);
    CHECK_MESSAGE(r.err.find(c.message) != std::string::npos, c.command << ": " << r.err);
    CHECK_MESSAGE(r.err.find("filesystem error") == std::string::npos, r.err);
  }
  CHECK(readText(dir / "afile") == "mine\n");
  removeScratch(dir);
}

TEST_CASE("batch and study: an existing --out must be empty or an earlier batch's folder, a run's or a user's folder is refused") {
  // A user's folder with a manifest.json of its own got it replaced, and a `terracut run` folder
  // became a batch folder, which the next `run --out` there deleted whole (its marker).
  const fs::path dir = scratchDir("batch_out_folder");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "runs": [{"soil.phi_deg": 30}]})");
  writeText(dir / "study.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "runs": [{"soil.phi_deg": 30}],
      "reference": {"run": {}}})");
  const std::string batch = "batch \"" + (dir / "plan.json").string() + "\" --quiet --out ";
  const std::string study = "study \"" + (dir / "study.json").string() + "\" --quiet --no-figures --out ";

  const fs::path mine = dir / "mine", fake = dir / "fake";
  fs::create_directories(mine);
  fs::create_directories(fake);
  writeText(mine / "manifest.json", "{\"my\": \"data\"}\n");
  const fs::path run = dir / "run_out";
  const CommandResult made = runTerracut("run \"" + (dir / "scene.json").string() + "\" --no-render --quiet --set duration=0.04 --out \"" +
                                             run.string() + "\"",
                                         dir);
  REQUIRE_MESSAGE(made.code == 0, made.err);
  REQUIRE(fs::exists(run / ".terracut-run"));
  writeText(fake / "batch.json", "{}\n");
  struct Case {
    fs::path out;
    const char* message;
  };
  const std::string slurm = "batch \"" + (dir / "plan.json").string() + "\" --slurm --dry-run --max-array-size 10 --out ";
  for (const std::string& cmd : {batch, study, slurm}) {
    for (const Case& c : {Case{mine, "no batch.json"}, Case{run, "output folder of a terracut run"},
                          Case{fake, "holds a batch.json that terracut batch did not write"}}) {
      const CommandResult r = runTerracut(cmd + "\"" + c.out.string() + "\"", dir);
      CHECK_MESSAGE(r.code == 2, cmd << c.out << ": " << r.err);
      CHECK_MESSAGE(r.err.find(c.message) != std::string::npos, r.err);
      CHECK_MESSAGE(r.err.find("give a new or empty folder") != std::string::npos, r.err);
    }
  }
  CHECK(readText(mine / "manifest.json") == "{\"my\": \"data\"}\n");
  CHECK_FALSE(fs::exists(mine / "batch.json"));
  CHECK_FALSE(fs::exists(run / "batch.json"));
  CHECK_FALSE(fs::exists(run / "runs"));
  CHECK(readText(fake / "batch.json") == "{}\n");

  // An empty folder is used; so is the folder of an earlier batch (a rerun, or --resume), and
  // a study's folder (a batch folder too).
  fs::create_directories(dir / "empty");
  const CommandResult e = runTerracut(batch + "\"" + (dir / "empty").string() + "\"", dir);
  CHECK_MESSAGE(e.code == 0, e.err);
  CHECK(fs::exists(dir / "empty" / "batch.json"));
  for (const char* extra : {"", " --resume"}) {
    const CommandResult again = runTerracut(batch + "\"" + (dir / "empty").string() + "\"" + extra, dir);
    CHECK_MESSAGE(again.code == 0, again.err);
  }
  const CommandResult st = runTerracut(study + "\"" + (dir / "empty").string() + "\"", dir);
  CHECK_MESSAGE(st.code == 0, st.err);
  const CommandResult st2 = runTerracut(study + "\"" + (dir / "empty").string() + "\" --resume", dir);
  CHECK_MESSAGE(st2.code == 0, st2.err);
  removeScratch(dir);
}

TEST_CASE("study: a rerun into the same folder keeps no figure or report of the earlier study, convergence.png only with a convergence") {
  // convergence.png of a study with a numeric axis stayed when a study without one (empty
  // convergence list) was run into the same folder, and --no-figures kept both old figures.
  // A stand-in for tools/plot_study.py (no matplotlib needed) that writes the figures as that
  // script does: pareto.png always, convergence.png when the convergence list is not empty.
  const fs::path dir = scratchDir("study_stale_figures");
  writeSliceStudy(dir, "axis.json", 0.05, R"(["normal_rms"])");
  writeText(dir / "list.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "runs": [{"cutting.slice_width": 0.1}, {"cutting.slice_width": 0.2}],
      "reference": {"run": {"cutting.slice_width": 0.05}}, "metrics": ["normal_rms"]})");
  writeText(dir / "plot.py",
            "import json, os, sys\nd = sys.argv[1]\ns = json.load(open(os.path.join(d, 'study.json')))\n"
            "open(os.path.join(d, 'pareto.png'), 'w').write('pareto %d' % len(s['runs']))\n"
            "if s['convergence']:\n  open(os.path.join(d, 'convergence.png'), 'w').write('convergence')\n");
  ::setenv("TERRACUT_PLOT_STUDY", (dir / "plot.py").c_str(), 1);
  const fs::path out = dir / "out";
  auto study = [&](const char* plan, const char* extra) {
    return runTerracut("study \"" + (dir / plan).string() + "\" --quiet --out \"" + out.string() + "\"" + extra, dir);
  };
  const CommandResult a = study("axis.json", "");
  CHECK_MESSAGE(a.code == 0, a.err);
  CHECK_FALSE(readJson(out / "study.json")["convergence"].empty());
  CHECK(fs::exists(out / "convergence.png"));
  CHECK(fs::exists(out / "pareto.png"));
  const CommandResult b = study("list.json", "");  // no product axis: no convergence
  CHECK_MESSAGE(b.code == 0, b.err);
  CHECK(readJson(out / "study.json")["convergence"].empty());
  CHECK_FALSE(fs::exists(out / "convergence.png"));
  CHECK(fs::exists(out / "pareto.png"));
  const CommandResult c = study("axis.json", " --resume");
  CHECK_MESSAGE(c.code == 0, c.err);
  CHECK(fs::exists(out / "convergence.png"));
  const CommandResult d = study("axis.json", " --report-only --no-figures");
  ::unsetenv("TERRACUT_PLOT_STUDY");
  CHECK_MESSAGE(d.code == 0, d.err);
  CHECK(fs::exists(out / "study.json"));
  CHECK_FALSE(fs::exists(out / "convergence.png"));
  CHECK_FALSE(fs::exists(out / "pareto.png"));
  // A study that fails (here its reference's forces.json is gone) leaves no report: the last
  // study's study.json, .csv and .md stayed, naming a reference the folder no longer had.
  const std::string ref = readJson(out / "study.json")["reference"]["id"];
  fs::remove(out / "runs" / ref / "forces.json");
  const CommandResult e = study("axis.json", " --report-only --no-figures");
  CHECK(e.code == 1);
  for (const char* f : {"study.json", "study.csv", "study.md"}) CHECK_MESSAGE(!fs::exists(out / f), f);
  removeScratch(dir);
}

TEST_CASE("study --report-only: a plan run that DIR lacks, or holds for another scene, is named and exits 1") {
  // The study judged DIR's runs alone: a plan run never made there was left out without a word
  // until 2026-12-25.
  const fs::path dir = scratchDir("study_report_only_missing");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "two.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "runs": [{"cutting.slice_width": 0.2}], "reference": {"run": {"cutting.slice_width": 0.1}}, "metrics": ["normal_rms"]})");
  writeText(dir / "three.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "runs": [{"cutting.slice_width": 0.2}, {"cutting.slice_width": 0.25}], "reference": {"run": {"cutting.slice_width": 0.1}},
      "metrics": ["normal_rms"]})");
  const fs::path out = dir / "out";
  auto study = [&](const char* plan, const char* extra) {
    return runTerracut("study \"" + (dir / plan).string() + "\" --quiet --no-figures --out \"" + out.string() + "\"" + extra, dir);
  };
  const CommandResult made = study("two.json", "");
  REQUIRE_MESSAGE(made.code == 0, made.err);
  const CommandResult same = study("two.json", " --report-only");
  CHECK_MESSAGE(same.code == 0, same.err);
  CHECK(same.err.find("study: plan run") == std::string::npos);
  const CommandResult more = study("three.json", " --report-only");
  CHECK_MESSAGE(more.code == 1, more.err);
  CHECK_MESSAGE(more.err.find("\"cutting.slice_width\":0.25") != std::string::npos, more.err);
  CHECK_MESSAGE(more.err.find("never run there") != std::string::npos, more.err);
  CHECK(fs::exists(out / "study.json"));  // still written
  // The base scene changed: the same ids (formed from the overrides), other resolved scenes.
  json scene = tinyCutScene();
  scene["dt"] = 0.01;
  writeText(dir / "scene.json", scene.dump(2));
  const CommandResult changed = study("two.json", " --report-only");
  CHECK_MESSAGE(changed.code == 1, changed.err);
  CHECK_MESSAGE(changed.err.find("another resolved scene") != std::string::npos, changed.err);
  removeScratch(dir);
}

TEST_CASE("study on Slurm: a study plan's batch --slurm, its tasks, then study --report-only judge every run as the local study does") {
  // The cluster path of a study, without a cluster: the array's tasks run by hand as
  // batch.sbatch would run them.
  const fs::path dir = scratchDir("study_on_slurm");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "plan.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "product": {"cutting.slice_width": [0.25, 0.2]}, "reference": {"run": {"cutting.slice_width": 0.1}},
      "metrics": ["normal_rms", "removed_volume"]})");
  const fs::path sl = dir / "sl", local = dir / "local";
  const json batch = slurmDryRun(dir, sl, 10);  // a task per run
  REQUIRE(batch["runs"].size() == 3);  // two product runs and the reference
  const std::string report = "study \"" + (dir / "plan.json").string() + "\" --quiet --no-figures --out \"";
  // Before any task (the array pending): the report has no run to judge and says so, exit 1.
  const CommandResult early = runTerracut(report + sl.string() + "\" --report-only", dir);
  CHECK_MESSAGE(early.code == 1, early.err);
  // The reference's task and one other: the third run pending is named, exit 1.
  const std::string task = "batch task \"" + sl.string() + "\" --task ";
  REQUIRE(runTerracut(task + "0", dir).code == 0);
  REQUIRE(runTerracut(task + "2", dir).code == 0);
  const CommandResult half = runTerracut(report + sl.string() + "\" --report-only", dir);
  CHECK_MESSAGE(half.code == 1, half.err);
  CHECK_MESSAGE(half.err.find("study: run " + batch["runs"][1]["id"].get<std::string>() + " ") != std::string::npos, half.err);
  CHECK_MESSAGE(half.err.find(" is pending in ") != std::string::npos, half.err);
  REQUIRE(runTerracut(task + "1", dir).code == 0);
  const CommandResult r = runTerracut(report + sl.string() + "\" --report-only", dir);
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const CommandResult l = runTerracut(report + local.string() + "\"", dir);
  REQUIRE_MESSAGE(l.code == 0, l.err);
  const json a = readJson(sl / "study.json"), b = readJson(local / "study.json");
  REQUIRE(a["runs"].size() == 3);
  REQUIRE(b["runs"].size() == 3);
  for (size_t i = 0; i < 3; ++i) {
    CHECK(a["runs"][i]["id"] == b["runs"][i]["id"]);
    CHECK(a["runs"][i]["status"] == "ok");
    CHECK(a["runs"][i]["errors"] == b["runs"][i]["errors"]);  // the same forces: the same errors
  }
  removeScratch(dir);
}

TEST_CASE("study: an undefined error (null) is neither fitted nor counted in a convergence") {
  // The surcharge without particles has a zero reference: its errors are null, and were counted
  // as fitted points (points_fitted 2, "- | 2 | 0" in study.md).
  const fs::path dir = scratchDir("study_null_errors");
  writeSliceStudy(dir, "study.json", 0.05, R"(["surcharge_rms", "removed_volume"])");
  const CommandResult r = runTerracut("study \"" + (dir / "study.json").string() + "\" --quiet --no-figures --out \"" +
                                          (dir / "out").string() + "\"",
                                      dir);
  CHECK_MESSAGE(r.code == 0, r.err);
  const json st = readJson(dir / "out" / "study.json");
  REQUIRE(st["convergence"].size() == 2);
  const json& q = st["convergence"][0];
  REQUIRE(q["metric"] == "surcharge_rms");
  REQUIRE(q["points"].size() == 2);
  for (const auto& p : q["points"]) CHECK(p[1].is_null());
  CHECK(q["points_fitted"] == 0);
  CHECK(q["points_at_round_off"] == 0);
  CHECK(q["order"].is_null());
  const json& v = st["convergence"][1];
  CHECK(v["metric"] == "removed_volume");
  CHECK(v["points_fitted"].get<int>() + v["points_at_round_off"].get<int>() == 2);  // defined errors still count
  CHECK(readText(dir / "out" / "study.md").find("| cutting.slice_width | {} | surcharge_rms | - | 0 | 0 |") !=
        std::string::npos);
  removeScratch(dir);
}

TEST_CASE("study: a product axis whose key holds '~' gives invalid runs and a study, not a raw pointer error") {
  // The default-settings mark built a JSON pointer from the key unescaped: "soil.~x" threw
  // "[json.exception.parse_error.108] ... escape character '~'" after the batch, no study.
  const fs::path dir = scratchDir("study_tilde_key");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "study.json", R"({"scene": "scene.json", "set": {"duration": 0.04},
      "product": {"soil.~x": [1, 2]}, "reference": {"run": {}}, "metrics": ["normal_rms"]})");
  const CommandResult r = runTerracut("study \"" + (dir / "study.json").string() + "\" --quiet --no-figures --out \"" +
                                          (dir / "out").string() + "\"",
                                      dir);
  CHECK(r.code == 1);  // the two runs are invalid
  CHECK_MESSAGE(r.err.find("json.exception") == std::string::npos, r.err);
  CHECK_MESSAGE(r.err.find("soil.~x: --set: unknown key") != std::string::npos, r.err);
  REQUIRE(fs::exists(dir / "out" / "study.json"));
  removeScratch(dir);
}

TEST_CASE("study with repeats: the reference is repeat 0, and its other repeats stay off the Pareto front and the fits") {
  // With repeats 2 the reference was the last repeat; its twin was judged against it at
  // 0.00 % and marked Pareto "yes", and counted in the convergence as a point at round-off.
  const fs::path dir = scratchDir("study_repeats_reference");
  writeText(dir / "scene.json", tinyCutScene().dump(2));
  writeText(dir / "study.json", R"({"scene": "scene.json", "set": {"duration": 0.04}, "repeats": 2,
      "product": {"cutting.slice_width": [0.1, 0.2]}, "reference": {"run": {"cutting.slice_width": 0.1}},
      "metrics": ["normal_rms"]})");
  const CommandResult r = runTerracut("study \"" + (dir / "study.json").string() + "\" --quiet --no-figures --out \"" +
                                          (dir / "out").string() + "\"",
                                      dir);
  REQUIRE_MESSAGE(r.code == 0, r.err);
  const json st = readJson(dir / "out" / "study.json");
  REQUIRE(st["runs"].size() == 4);
  int refs = 0, repeats = 0;
  for (const auto& e : st["runs"]) {
    const bool is_ref_setting = e["overrides"]["cutting.slice_width"] == 0.1;
    if (e["reference"].get<bool>()) {
      ++refs;
      CHECK(e["id"].get<std::string>().ends_with("-0"));
    }
    if (e.value("reference_repeat", false)) {
      ++repeats;
      CHECK(is_ref_setting);
      CHECK(e["id"].get<std::string>().ends_with("-1"));
      CHECK_FALSE(e["pareto"].get<bool>());
    }
    if (!is_ref_setting) CHECK_FALSE(e.value("reference_repeat", false));
  }
  CHECK(refs == 1);
  CHECK(repeats == 1);
  REQUIRE(st["convergence"].size() == 1);
  CHECK(st["convergence"][0]["points"].size() == 2);  // the two repeats of slice width 0.2
  CHECK(readText(dir / "out" / "study.md").find("| reference (repeat)") != std::string::npos);
  removeScratch(dir);
}

TEST_CASE("study: the figure script gets the folder as one argument whatever its name, and a failing script is named with its last line") {
  // Stand-ins for tools/plot_study.py (TERRACUT_PLOT_STUDY), so that no matplotlib is needed:
  // one writes how many arguments it got and the first into that folder, one raises.
  const fs::path dir = scratchDir("study_figures");
  writeSliceStudy(dir, "study.json", 0.1, R"(["normal_rms"])");
  writeText(dir / "good_plot.py",
            "import os, sys\nopen(os.path.join(sys.argv[1], 'argv.txt'), 'w').write('%d\\n%s' % (len(sys.argv) - 1, sys.argv[1]))\n"
            "print('drawn')\n");
  writeText(dir / "bad_plot.py", "print('drawing')\nraise ValueError('no figure today')\n");
  const std::string study = "study \"" + (dir / "study.json").string() + "\" --quiet --out ";

  // A folder whose name a shell would split or end early: a quote and spaces.
  ::setenv("TERRACUT_PLOT_STUDY", (dir / "good_plot.py").c_str(), 1);
  const fs::path quoted = dir / "it's a study";
  const CommandResult ok = runTerracut(study + "\"" + quoted.string() + "\"", dir);
  CHECK_MESSAGE(ok.code == 0, ok.err);
  REQUIRE(fs::exists(quoted / "argv.txt"));
  CHECK(readText(quoted / "argv.txt") == "1\n" + fs::absolute(quoted).string());
  CHECK(fs::exists(quoted / "study.json"));
  CHECK_FALSE(fs::exists(quoted / "figures.log"));  // removed after a success

  ::setenv("TERRACUT_PLOT_STUDY", (dir / "bad_plot.py").c_str(), 1);
  const CommandResult bad = runTerracut(study + "\"" + (dir / "failed").string() + "\"", dir);
  ::unsetenv("TERRACUT_PLOT_STUDY");
  CHECK(bad.code == 1);
  CHECK(bad.err.find("study figures") != std::string::npos);
  CHECK(bad.err.find("ValueError: no figure today") != std::string::npos);
  CHECK(bad.err.find("figures.log") != std::string::npos);
  REQUIRE(fs::exists(dir / "failed" / "figures.log"));
  CHECK(readText(dir / "failed" / "figures.log").find("drawing") != std::string::npos);
  CHECK(fs::exists(dir / "failed" / "study.json"));  // the tables are written before the figures
  removeScratch(dir);
}
