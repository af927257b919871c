// The hard-case suite (experiments/hard/*.json, written by experiments/hard/make_cases.py):
// each file holds a scene and its expectations; every case is stepped to its end and checked
// for finite logs (nothing repaired), a closed volume budget, a force continuous in time
// within the stated bound, and an FEE force that never points along the tool's motion.
// An expectation listed under "known_failures" was measured to fail on this branch (the reason
// names the change expected to fix it, or says it is open): it is evaluated and its outcome
// reported with MESSAGE, without failing; all others are CHECKed.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim/sim_helpers.h"

using nlohmann::json;
namespace fs = std::filesystem;
using terracut::simtest::allFinite;

namespace {

struct Outcome {
  bool ok = true;
  std::string detail;
};

double norm3(const json& v) {
  return std::sqrt(v[0].get<double>() * v[0].get<double>() + v[1].get<double>() * v[1].get<double>() +
                   v[2].get<double>() * v[2].get<double>());
}

/// Check one expectation; known failures (known_failures) are reported, not failed.
void expectThat(const std::string& file, const json& expect, const std::string& name, const Outcome& o) {
  const bool known = expect.contains("known_failures") && expect["known_failures"].contains(name);
  if (known) {
    if (o.ok) {
      MESSAGE(file << ": " << name << " now holds (" << o.detail << "); its known_failures entry can go");
    } else {
      MESSAGE(file << ": " << name << " fails as known (" << o.detail << "): "
                   << expect["known_failures"][name].get<std::string>());
    }
    return;
  }
  CHECK_MESSAGE(o.ok, file << ": " << name << ": " << o.detail);
}

}  // namespace

TEST_CASE("hard-case suite: finite logs, closed budget, continuous force, FEE opposing the motion") {
  const fs::path dir = fs::path(TERRACUT_SOURCE_DIR) / "experiments" / "hard";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() >= 18);
  for (const fs::path& path : files) {
    const std::string name = path.filename().string();
    CAPTURE(name);
    std::ifstream in(path);
    const json doc = json::parse(in);
    REQUIRE(doc.contains("scene"));
    REQUIRE(doc.contains("expect"));
    const json& expect = doc["expect"];
    const terracut::Scene scene = terracut::loadSceneJson(doc["scene"], dir.string());
    terracut::Simulation sim(scene);
    while (!sim.done()) sim.step();
    const json forces = sim.forcesJson();
    const json summary = sim.summaryJson();
    const json& steps = forces["steps"];
    REQUIRE(steps.size() == size_t(scene.stepCount()));

    // Every logged number finite, none repaired.
    std::string where;
    CHECK_MESSAGE(allFinite(forces, &where), name << ": forces " << where);
    CHECK_MESSAGE(allFinite(summary, &where), name << ": summary " << where);
    for (const auto& s : steps) CHECK_MESSAGE(!s.contains("nonfinite_repaired"), name << ": step " << s["step"]);

    // Budget closed.
    const double budget = summary["volume"]["budget_max_relative_error"].get<double>();
    expectThat(name, expect, "budget_tol",
               {budget <= expect["budget_tol"].get<double>(), "budget_max_relative_error " + std::to_string(budget)});

    // Force magnitudes, jumps, direction against the motion.
    std::vector<double> mags, active_mags;
    double max_jump = 0.0, worst_along = -1.0;
    int worst_step = -1, active = 0;
    for (size_t k = 0; k < steps.size(); ++k) {
      const json& f = steps[k]["fee"]["force"];
      const json& v = steps[k]["tool"]["velocity"];
      const double fm = norm3(f), vm = norm3(v);
      mags.push_back(fm);
      if (steps[k]["fee"]["slices_active"].get<int>() > 0) {
        ++active;
        active_mags.push_back(fm);
      }
      if (k > 0) {
        const json& g = steps[k - 1]["fee"]["force"];
        double d2 = 0.0;
        for (int a = 0; a < 3; ++a) d2 += std::pow(f[a].get<double>() - g[a].get<double>(), 2);
        max_jump = std::max(max_jump, std::sqrt(d2));
      }
      if (fm > 0.0 && vm > 0.0) {
        double dot = 0.0;
        for (int a = 0; a < 3; ++a) dot += f[a].get<double>() * v[a].get<double>();
        const double along = dot / (fm * vm);  // cosine of the angle between force and motion
        if (along > worst_along) {
          worst_along = along;
          worst_step = int(k) + 1;
        }
      }
    }
    const double peak = mags.empty() ? 0.0 : *std::max_element(mags.begin(), mags.end());
    CHECK_MESSAGE(active >= expect["min_active_steps"].get<int>(), name << ": " << active << " steps with active slices");
    const double jump_ratio = peak > 0.0 ? max_jump / peak : 0.0;
    // 1e-9 of slack: a force falling to zero is a jump of exactly the peak (ratio 1).
    expectThat(name, expect, "max_jump_ratio",
               {jump_ratio <= expect["max_jump_ratio"].get<double>() + 1e-9,
                "max |dF| / max |F| = " + std::to_string(jump_ratio) + " (peak " + std::to_string(peak) + " N)"});
    if (expect.contains("max_over_median") && !active_mags.empty()) {
      std::vector<double> sorted = active_mags;
      std::sort(sorted.begin(), sorted.end());
      const double med = sorted[sorted.size() / 2];
      const double ratio = med > 0.0 ? sorted.back() / med : 0.0;
      expectThat(name, expect, "max_over_median",
                 {ratio <= expect["max_over_median"].get<double>(), "max |F| / median |F| = " + std::to_string(ratio)});
    }
    if (expect["fee_opposes_motion"].get<bool>()) {
      expectThat(name, expect, "fee_opposes_motion",
                 {worst_along <= 1e-9, "cos(F, v) = " + std::to_string(worst_along) + " at step " + std::to_string(worst_step)});
    }
  }
}
