// --threads (core/lanes.h): the split of a step into two lanes is fixed, so a run's log is
// byte-identical for 1 and 2 threads, with particles and their surcharge on and a dome that
// only one half of the blade meets (the two slope lanes then see different terrain).
#include "sim/sim_helpers.h"

#include <string>

using namespace terracut::simtest;

namespace {
nlohmann::json domeCutScene() {
  nlohmann::json s = tinyCutScene();
  s["name"] = "sim_threads_dome";
  s["duration"] = 0.6;
  s["grid"]["dx"] = 0.05;
  s["grid"]["min"] = {-1, -1.2, -1};
  s["grid"]["max"] = {3.0, 1.2, 1.0};
  s["terrain"] = {{"type", "dome"}, {"height", 0.0}, {"center", {1.0, 0.5}}, {"radius", 0.6}, {"dome_height", 0.3}};
  s["particles"] = {{"enabled", true}, {"radius", 0.05}, {"max_count", 400}};
  return s;
}
}  // namespace

TEST_CASE("--threads 1 and 2 write the same forces.json, byte for byte") {
  const fs::path work = scratchDir("threads");
  writeText(work / "scene.json", domeCutScene().dump(2));
  std::string logs[2];
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    const fs::path out = work / ("out" + std::to_string(threads));
    const CommandResult r = runTerracut("run \"" + (work / "scene.json").string() + "\" --out \"" + out.string() +
                                            "\" --slices --quiet --threads " + std::to_string(threads),
                                        work);
    REQUIRE_MESSAGE(r.code == 0, r.err);
    CHECK(readJson(out / "summary.json")["threads"] == threads);
    logs[threads - 1] = readText(out / "forces.json");
  }
  const nlohmann::json log = nlohmann::json::parse(logs[0]);
  int active = 0, particles = 0;
  for (const auto& step : log["steps"]) {
    active += step["fee"]["slices_active"].get<int>();
    particles = std::max(particles, step["particles"]["count"].get<int>());
  }
  MESSAGE("active slices over the run: " << active << ", particles at most " << particles);
  REQUIRE(active > 0);
  REQUIRE(particles > 0);  // the surcharge path runs too
  CHECK(logs[0] == logs[1]);
  removeScratch(work);
}

TEST_CASE("--threads outside 1..2 is bad input (exit 2) that names the flag") {
  const fs::path work = scratchDir("threads_bad");
  writeText(work / "scene.json", tinyCutScene().dump(2));
  for (const char* bad : {"0", "3", "two"}) {
    CAPTURE(bad);
    const CommandResult r = runTerracut(
        "run \"" + (work / "scene.json").string() + "\" --out \"" + (work / "out").string() + "\" --threads " + bad, work);
    CHECK(r.code == 2);
    CHECK(r.err.find("--threads") != std::string::npos);
    CHECK_FALSE(fs::exists(work / "out"));
  }
  removeScratch(work);
}
