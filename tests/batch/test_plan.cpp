// Batch plans (src/batch/plan.h), run ids and the Slurm array layout (src/batch/slurm.h):
// strict validation, expansion of product x runs over set, ids that depend only on the
// overrides, and array tasks that cover every run exactly once below MaxArraySize.
#include <doctest/doctest.h>

#include <set>

#include "batch/plan.h"
#include "batch/run_id.h"
#include "batch/slurm.h"
#include "sim/sim_helpers.h"

using namespace terracut;
using namespace terracut::batch;
using namespace terracut::simtest;
using nlohmann::json;

namespace {

/// A scratch folder with the tiny scene in it; plans are parsed as if they lay beside it.
struct PlanDir {
  fs::path dir = scratchDir("plan");
  fs::path plan = dir / "plan.json";
  PlanDir() { writeText(dir / "scene.json", tinyCutScene().dump(2)); }
  ~PlanDir() { removeScratch(dir); }
  Plan parse(const std::string& text, bool validate = true) const { return parsePlan(json::parse(text), plan, validate); }
};

std::string errorOf(const PlanDir& d, const std::string& text) {
  try {
    d.parse(text);
  } catch (const PlanError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("plan: product x runs over set, in order, each with its overrides") {
  PlanDir d;
  const Plan p = d.parse(R"({"scene": "scene.json", "set": {"duration": 0.1, "soil.c": 5},
      "product": {"grid.dx": [0.2, 0.1], "cutting.slice_width": [0.1, 0.2, 0.3]},
      "runs": [{"soil.phi_deg": 30}, {"soil.c": 7}]})");
  REQUIRE(p.runs.size() == 2 * 3 + 2);
  std::set<std::string> ids;
  for (const auto& r : p.runs) {
    CHECK(r.valid);
    CHECK(r.overrides["duration"] == 0.1);
    CHECK(r.scene_hash.size() == 16);
    ids.insert(r.id);
  }
  CHECK(ids.size() == p.runs.size());
  CHECK(p.runs[6].overrides["soil.phi_deg"] == 30);
  CHECK(p.runs[6].overrides["soil.c"] == 5);   // from set
  CHECK(p.runs[7].overrides["soil.c"] == 7);   // a run's own value wins over set
  CHECK_FALSE(p.render);                        // render defaults to false
  const auto args = p.runArgs(p.runs[0], "OUT");
  CHECK(std::find(args.begin(), args.end(), "--no-render") != args.end());
  CHECK(std::find(args.begin(), args.end(), "grid.dx=0.2") != args.end());
  // One thread per run: the pool runs --jobs of them side by side.
  const auto threads = std::find(args.begin(), args.end(), "--threads");
  REQUIRE(threads != args.end());
  CHECK(*(threads + 1) == "1");
}

TEST_CASE("plan: run ids depend on the overrides only, not on their order or the plan") {
  PlanDir d;
  const Plan a = d.parse(R"({"scene": "scene.json", "product": {"grid.dx": [0.2, 0.1], "cutting.slice_width": [0.1, 0.2]}})");
  const Plan b = d.parse(R"({"scene": "scene.json", "product": {"cutting.slice_width": [0.2, 0.1], "grid.dx": [0.1, 0.2]},
                             "runs": [{"soil.c": 1}]})");
  std::set<std::string> ia, ib;
  for (const auto& r : a.runs) ia.insert(r.id);
  for (const auto& r : b.runs) ib.insert(r.id);
  for (const auto& id : ia) CHECK(ib.count(id) == 1);
  CHECK(runId(json{{"a", 1}, {"b", 2}}, 0, 1) == runId(json::parse(R"({"b": 2, "a": 1})"), 0, 1));
  // The ids of existing batch folders (docs/batch.md, "Run ids"): the hash must not change.
  CHECK(runId(json::parse(R"({"cutting.slice_width": 0.1, "duration": 0.2, "grid.dx": 0.2})"), 0, 1) ==
        "ra2af130f7517");
  CHECK(fnv1a64("") == kHashBasis);
  CHECK(fnv1a64("a") == ((kHashBasis ^ 0x61ULL) * 1099511628211ULL));
  CHECK(runId(json{{"a", 1}}, 0, 1) != runId(json{{"a", 2}}, 0, 1));
  CHECK(runId(json{{"a", 1}}, 1, 3) == runId(json{{"a", 1}}, 0, 1) + "-1");
  // Repeats: each run repeated, ids distinct.
  const Plan r = d.parse(R"({"scene": "scene.json", "runs": [{"soil.c": 1}], "repeats": 3})");
  REQUIRE(r.runs.size() == 3);
  CHECK(r.runs[0].id != r.runs[2].id);
}

TEST_CASE("plan: a malformed plan is refused whole, naming the key") {
  PlanDir d;
  CHECK(errorOf(d, R"({"scene": "scene.json", "prodcut": {"grid.dx": [0.1]}})").find("plan.prodcut") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "product": {"grid.dx": 0.1}})").find("plan.product.grid.dx") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "product": {"grid.dx": []}})").find("plan.product.grid.dx") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "missing.json"})").find("plan.scene") != std::string::npos);
  CHECK(errorOf(d, R"({"set": {}})").find("plan.scene") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "runs": {"soil.c": 1}})").find("plan.runs") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "repeats": 0})").find("plan.repeats") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "render": "yes"})").find("plan.render") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "slurm": {"tiem": "1:00"}})").find("plan.slurm.tiem") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "metrics": ["normal_rms", "speed"]})").find("speed") != std::string::npos);
  // An empty list was the default four without a word, a name twice a column twice.
  CHECK(errorOf(d, R"({"scene": "scene.json", "metrics": []})").find("plan.metrics: is empty") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "metrics": ["normal_rms", "normal_rms"]})")
            .find("plan.metrics: names 'normal_rms' twice") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "reference": {"analytic": "dome"}})").find("plan.reference.analytic") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "runs": [{"soil.c": 1}, {"soil.c": 1}]})").find("same overrides") != std::string::npos);
}

TEST_CASE("plan: more than kMaxPlanRuns runs is refused before anything is expanded") {
  // Five axes of 20 values: 3.2 million runs, which the plan used to expand, check pairwise for
  // duplicates and validate one by one (still going after 60 s).
  PlanDir d;
  json axes = json::object();
  for (const char* k : {"soil.phi_deg", "soil.delta_deg", "soil.c", "soil.ca", "soil.gamma"}) {
    json v = json::array();
    for (int i = 0; i < 20; ++i) v.push_back(10 + i);
    axes[k] = v;
  }
  const std::string big = json({{"scene", "scene.json"}, {"product", axes}}).dump();
  const std::string e = errorOf(d, big);
  CHECK(e.find("plan.product") != std::string::npos);
  CHECK(e.find("3200000 runs") != std::string::npos);
  CHECK(e.find("20 x 20 x 20 x 20 x 20") != std::string::npos);
  // Listed runs times repeats: 100 x 2000.
  json runs = json::array();
  for (int i = 0; i < 100; ++i) runs.push_back({{"soil.c", i}});
  CHECK(errorOf(d, json({{"scene", "scene.json"}, {"runs", runs}, {"repeats", 2000}}).dump()).find("plan.runs") !=
        std::string::npos);
  // repeats beyond the cap, and beyond an int (get<int>() wrapped 2^32 + 1 to 1).
  CHECK(errorOf(d, R"({"scene": "scene.json", "repeats": 100001})").find("plan.repeats") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "repeats": 4294967297})").find("plan.repeats") != std::string::npos);
  // At the cap's side: 10 x 10 x 10 runs x 100 repeats is 100,000, expanded (scenes not loaded).
  json small = json::object();
  for (const char* k : {"soil.phi_deg", "soil.delta_deg", "soil.c"}) {
    json v = json::array();
    for (int i = 0; i < 10; ++i) v.push_back(10 + i);
    small[k] = v;
  }
  const Plan p = d.parse(json({{"scene", "scene.json"}, {"product", small}, {"repeats", 100}}).dump(), false);
  CHECK(p.runs.size() == 100000);
  std::set<std::string> ids;
  for (const RunSpec& r : p.runs) ids.insert(r.id);
  CHECK(ids.size() == 100000);
}

TEST_CASE("plan: an analytic reference that does not apply to one run refuses the plan before it runs") {
  PlanDir d;
  // The tiny scene is a plate in a straight cut on flat ground: the reference applies.
  const Plan ok = d.parse(R"({"scene": "scene.json", "reference": {"analytic": "flat_cut"}, "runs": [{"grid.dx": 0.05}]})");
  CHECK(ok.runs.size() == 1);
  // One run a bucket, one with particles: each names the key that makes it unfit and the run.
  const std::string bucket = errorOf(d, R"({"scene": "scene.json", "reference": {"analytic": "flat_cut"},
      "runs": [{"grid.dx": 0.05}, {"tool.shape.type": "bucket"}]})");
  CHECK(bucket.find("plan.reference.analytic") != std::string::npos);
  CHECK(bucket.find("tool.shape.type") != std::string::npos);
  CHECK(bucket.find("bucket") != std::string::npos);
  const std::string particles = errorOf(d, R"({"scene": "scene.json", "reference": {"analytic": "flat_cut"},
      "set": {"particles.enabled": true}})");
  CHECK(particles.find("particles.enabled") != std::string::npos);
  // A run whose own overrides are invalid stays a failed run, as without the reference.
  const Plan p = d.parse(R"({"scene": "scene.json", "reference": {"analytic": "flat_cut"}, "runs": [{"soil.no_such_key": 1}]})");
  REQUIRE(p.runs.size() == 1);
  CHECK_FALSE(p.runs[0].valid);
}

TEST_CASE("plan: a run with invalid overrides fails alone, its error names the run and the key") {
  PlanDir d;
  const Plan p = d.parse(R"({"scene": "scene.json", "runs": [{"soil.c": 1}, {"soil.no_such_key": 1}, {"soil.phi_deg": "steep"}]})");
  REQUIRE(p.runs.size() == 3);
  CHECK(p.runs[0].valid);
  CHECK_FALSE(p.runs[1].valid);
  CHECK(p.runs[1].error.find(p.runs[1].id) != std::string::npos);
  CHECK(p.runs[1].error.find("soil.no_such_key") != std::string::npos);
  CHECK_FALSE(p.runs[2].valid);
  CHECK(p.runs[2].error.find("soil.phi_deg") != std::string::npos);
}

TEST_CASE("plan: a base scene that no run's overrides make valid refuses the plan, naming the scene file") {
  // Each run was "invalid" with the base scene's own error and the batch exited 1, the file
  // never named; with one run that mends it, only the others are invalid.
  const fs::path dir = fs::temp_directory_path() / ("terracut_test_plan_badbase_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "scene.json") << R"({"terrain": {"type": "plane", "radius": 3}})";  // radius: dome only
  std::ofstream(dir / "all.json") << R"({"scene": "scene.json", "runs": [{"dt": 0.01}, {"dt": 0.02}]})";
  std::ofstream(dir / "one.json") << R"({"scene": "scene.json", "runs": [{"dt": 0.01}, {"terrain.type": "dome"}]})";
  try {
    (void)loadPlan(dir / "all.json", true);
    FAIL("no error");
  } catch (const PlanError& e) {
    const std::string m = e.what();
    CHECK_MESSAGE(m.find("plan.scene: " + (dir / "scene.json").string() + ": terrain.radius") != std::string::npos, m);
    CHECK_MESSAGE(m.find("(no run's overrides make it valid)") != std::string::npos, m);
  }
  const Plan p = loadPlan(dir / "one.json", true);
  REQUIRE(p.runs.size() == 2);
  CHECK_FALSE(p.runs[0].valid);
  CHECK(p.runs[1].valid);
  fs::remove_all(dir);
}

TEST_CASE("plan: two runs spelled differently that resolve to one scene are refused, naming both") {
  // "duration": [1, 1.0] ran twice under two ids until 2026-12-25 (the duplicate check compared
  // the overrides as written).
  PlanDir d;
  const std::string twice = errorOf(d, R"({"scene": "scene.json", "product": {"duration": [1, 1.0]}})");
  CHECK_MESSAGE(twice.find("plan.runs") != std::string::npos, twice);
  CHECK_MESSAGE(twice.find("resolve to the same scene") != std::string::npos, twice);
  CHECK_MESSAGE(twice.find("{\"duration\":1}") != std::string::npos, twice);
  CHECK_MESSAGE(twice.find("{\"duration\":1.0}") != std::string::npos, twice);
  // The same through `runs`, an integer against a float.
  CHECK(errorOf(d, R"({"scene": "scene.json", "runs": [{"soil.c": 1}, {"soil.c": 1.0}]})").find("resolve to the same scene") !=
        std::string::npos);
  // A key set to the base scene's own value, beside the run without it.
  CHECK(errorOf(d, R"({"scene": "scene.json", "runs": [{}, {"cutting.slice_width": 0.1}]})").find("resolve to the same scene") !=
        std::string::npos);
  // Repeats of one run share their scene: not a duplicate. Nor is a reference-only run that
  // repeats a run in another spelling (it is judged, not compared with itself).
  CHECK(d.parse(R"({"scene": "scene.json", "repeats": 3})").runs.size() == 3);
  CHECK(d.parse(R"({"scene": "scene.json", "product": {"soil.c": [1, 2]}, "reference": {"run": {"soil.c": 2.0}}})").runs.size() == 3);
  // Distinct values stay distinct runs; without validating the scenes nothing is compared.
  CHECK(d.parse(R"({"scene": "scene.json", "product": {"duration": [0.04, 0.05]}})").runs.size() == 2);
  CHECK(d.parse(R"({"scene": "scene.json", "product": {"duration": [1, 1.0]}})", false).runs.size() == 2);
}

TEST_CASE("plan: an empty product is refused (it would add a run of set alone)") {
  PlanDir d;
  const std::string e = errorOf(d, R"({"scene": "scene.json", "product": {}, "runs": [{"soil.c": 1}]})");
  CHECK_MESSAGE(e.find("plan.product") != std::string::npos, e);
  CHECK_MESSAGE(e.find("no axes") != std::string::npos, e);
  CHECK(errorOf(d, R"({"scene": "scene.json", "product": {}})").find("no axes") != std::string::npos);
  // Without product: the runs alone, or the one run of set.
  CHECK(d.parse(R"({"scene": "scene.json", "runs": [{"soil.c": 1}]})").runs.size() == 1);
  CHECK(d.parse(R"({"scene": "scene.json"})").runs.size() == 1);
}

TEST_CASE("plan: a study's reference run is added once, not duplicated") {
  PlanDir d;
  const Plan in = d.parse(R"({"scene": "scene.json", "product": {"grid.dx": [0.2, 0.1]}, "reference": {"run": {"grid.dx": 0.1}}})");
  CHECK(in.runs.size() == 2);
  const Plan out = d.parse(R"({"scene": "scene.json", "product": {"grid.dx": [0.2, 0.1]}, "reference": {"run": {"grid.dx": 0.05}}})");
  REQUIRE(out.runs.size() == 3);
  CHECK(out.runs[2].reference_only);
  CHECK(out.runs[2].overrides["grid.dx"] == 0.05);
}

TEST_CASE("slurm: MaxArraySize parsed from scontrol, array tasks cover every run once") {
  CHECK(parseMaxArraySize("AuthType                = auth/munge\nMaxArraySize            = 40001\nMaxJobCount = 10000\n") == 40001);
  CHECK(parseMaxArraySize("nothing here") == 0);
  CHECK(parseMaxArraySize("MaxArraySize=7") == 7);
  CHECK(parseMaxArraySize("MaxArraySize = \n") == 0);
  // Beyond Slurm's own largest array (and beyond an int, which threw a bare "stoi"): that largest.
  CHECK(parseMaxArraySize("MaxArraySize = 4000002\n") == kMaxSlurmArray);
  CHECK(parseMaxArraySize("MaxArraySize = 99999999999999999999\n") == kMaxSlurmArray);
  // The first occurrence followed by "= digits" counts.
  CHECK(parseMaxArraySize("MaxArraySizeX\nMaxArraySize\t=\t12 \n") == 12);
  CHECK(parseMaxArraySize("MaxArraySize : 5\nMaxArraySize = 9\n") == 9);
  for (int m : {1, 2, 7, 1001}) {
    for (int n : {1, 5, 1000, 1001, 1002, 2003, 10000}) {
      const ArrayLayout l = arrayLayout(n, m);
      CAPTURE(n);
      CAPTURE(m);
      CHECK(l.tasks <= m);                                  // indices 0 .. tasks-1 < MaxArraySize
      CHECK(l.tasks * l.runs_per_task >= n);                // every run has a task
      CHECK((l.tasks - 1) * l.runs_per_task < n);           // no empty task
      if (n <= m) CHECK(l.runs_per_task == 1);              // one run per task when it fits
    }
  }
  CHECK(arrayLayout(10000, 1001).runs_per_task == 10);
  CHECK(arrayLayout(10000, 1001).tasks == 1000);
}

TEST_CASE("slurm: the sbatch script carries the array, limits and extra lines") {
  SlurmOptions o;
  o.settings.time = "00:10:00";
  o.settings.mem = "500M";
  o.settings.max_parallel = 3;
  o.settings.extra = {"--account=soil", "#SBATCH --qos=low"};
  const std::string s = sbatchScript("/tmp/b", "/opt/terracut", arrayLayout(10, 1001), o);
  CHECK(s.find("#SBATCH --array=0-9%3\n") != std::string::npos);
  CHECK(s.find("#SBATCH --time=00:10:00\n") != std::string::npos);
  CHECK(s.find("#SBATCH --mem=500M\n") != std::string::npos);
  CHECK(s.find("#SBATCH --account=soil\n") != std::string::npos);
  CHECK(s.find("#SBATCH --qos=low\n") != std::string::npos);
  CHECK(s.find("'/opt/terracut' batch task '/tmp/b' --task \"$SLURM_ARRAY_TASK_ID\"") != std::string::npos);
  o.settings.max_parallel = 0;
  CHECK(sbatchScript("/tmp/b", "/opt/terracut", arrayLayout(2003, 1001), o).find("#SBATCH --array=0-667\n") != std::string::npos);
  // The task logs' path, as sbatch's directive parser reads it (tried on a local Slurm):
  // in double quotes, `"` escaped, `%` doubled, Slurm's own %A_%a left as they are.
  CHECK(s.find("#SBATCH --output=\"/tmp/b/slurm/task_%A_%a.log\"\n") != std::string::npos);
  const std::string odd = sbatchScript("/tmp/it's 50% \"odd\"", "/opt/terracut", arrayLayout(2, 1001), o);
  CHECK(odd.find("#SBATCH --output=\"/tmp/it's 50%% \\\"odd\\\"/slurm/task_%A_%a.log\"\n") != std::string::npos);
  CHECK(sbatchPathProblem("/tmp/it's 50% \"odd\"").empty());
  CHECK(sbatchPathProblem("/tmp/back\\slash").find("backslash") != std::string::npos);
  CHECK(sbatchPathProblem("/tmp/two\nlines").find("line break") != std::string::npos);
  CHECK_THROWS_AS(sbatchScript("/tmp/back\\slash", "/opt/terracut", arrayLayout(2, 1001), o), terracut::Error);
}

TEST_CASE("slurm: a control character in a value for the script is refused (plan key, or sbatchScript itself)") {
  CHECK(controlCharacterProblem("00:30:00").empty());
  CHECK(controlCharacterProblem("--account=soil lab 50%").empty());
  CHECK(controlCharacterProblem("00:30:00\ntouch x").find("line break (\\n) at character 9") != std::string::npos);
  CHECK(controlCharacterProblem(std::string("a\0b", 3)).find("NUL") != std::string::npos);
  CHECK(controlCharacterProblem("a\x7f").find("0x7F at character 2") != std::string::npos);
  CHECK(quoted("a\nb") == "\"a\\nb\"");
  PlanDir d;
  CHECK(errorOf(d, R"({"scene": "scene.json", "slurm": {"time": "00:30:00\ntouch /tmp/INJECTED"}})")
            .find("plan.slurm.time: \"00:30:00\\ntouch /tmp/INJECTED\" holds a line break") != std::string::npos);
  CHECK(errorOf(d, R"({"scene": "scene.json", "slurm": {"extra": ["--qos=a", "--x\r"]}})").find("plan.slurm.extra[1]") !=
        std::string::npos);
  // A library caller that skips the plan's checks: the script is not written.
  SlurmOptions o;
  o.settings.mem = "2G\n#SBATCH --mem=1T";
  CHECK_THROWS_WITH_AS(sbatchScript("/tmp/b", "/opt/terracut", arrayLayout(2, 1001), o),
                       doctest::Contains("slurm.mem"), terracut::Error);
  o.settings.mem = "2G";
  o.settings.extra = {"--qos=low\ntouch x"};
  CHECK_THROWS_WITH_AS(sbatchScript("/tmp/b", "/opt/terracut", arrayLayout(2, 1001), o),
                       doctest::Contains("slurm.extra[0]"), terracut::Error);
  o.settings.extra.clear();
  CHECK_THROWS_AS(sbatchScript("/tmp/a\tb", "/opt/terracut", arrayLayout(2, 1001), o), terracut::Error);
  CHECK(sbatchPathProblem("/tmp/a\tb").find("tab") != std::string::npos);
}

TEST_CASE("slurm: max_parallel is read whole, up to Slurm's largest array (4,000,001), never wrapped") {
  // get<int>() wrapped: 4294967297 became --array=0-0%1, 4294967296 no limit, and 3000000000
  // was refused as "must be an integer >= 0".
  PlanDir d;
  for (const char* k : {"4294967297", "4294967296", "3000000000", "4000002", "18446744073709551615", "-1", "8.5", "\"8\""}) {
    const std::string e = errorOf(d, std::string(R"({"scene": "scene.json", "slurm": {"max_parallel": )") + k + "}}");
    CAPTURE(k);
    CHECK(e.find("plan.slurm.max_parallel: must be an integer in [0, 4000001]") != std::string::npos);
    CHECK(e.find(std::string("got ") + k) != std::string::npos);
  }
  CHECK(d.parse(R"({"scene": "scene.json", "slurm": {"max_parallel": 4000001}})", false).slurm.max_parallel == 4000001);
  CHECK(d.parse(R"({"scene": "scene.json", "slurm": {"max_parallel": 0}})", false).slurm.max_parallel == 0);
  SlurmOptions o;
  o.settings.max_parallel = d.parse(R"({"scene": "scene.json", "slurm": {"max_parallel": 3000000}})", false).slurm.max_parallel;
  CHECK(sbatchScript("/tmp/b", "/opt/terracut", arrayLayout(10, 1001), o).find("#SBATCH --array=0-9%3000000\n") !=
        std::string::npos);
}

TEST_CASE("slurm: the job id of sbatch --parsable, after warning lines and with a cluster") {
  CHECK(parseSubmitJobId("4711\n") == "4711");
  CHECK(parseSubmitJobId("4711;cluster-a\n") == "4711");
  CHECK(parseSubmitJobId("sbatch: warning: 12 nodes requested\n803\n") == "803");
  CHECK(parseSubmitJobId("12 of them\n42\n") == "42");  // a line must be digits only, or digits;cluster
  CHECK(parseSubmitJobId("4711") == "");                  // no line end yet
  CHECK(parseSubmitJobId("sbatch: error: Batch job submission failed\n") == "");
  CHECK(parseSubmitJobId("") == "");
  CHECK(parseSubmitJobId("\n;x\n") == "");
}
