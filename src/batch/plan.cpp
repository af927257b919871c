#include "batch/plan.h"

#include <algorithm>
#include <cstdio>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "batch/manifest.h"
#include "batch/run_id.h"
#include "batch/slurm.h"
#include "batch/study.h"
#include "core/error.h"
#include "scene/scene.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terracut::batch {

namespace {

const std::set<std::string> kPlanKeys = {"name", "description", "scene", "set", "product", "runs",
                                         "repeats", "render", "timeout_s", "slurm", "reference",
                                         "metrics", "pareto_time"};
const std::set<std::string> kSlurmKeys = {"time", "mem", "max_parallel", "partition", "extra"};

[[noreturn]] void bad(const fs::path& path, const std::string& key, const std::string& msg) {
  throw PlanError(path.string() + ": plan." + key + ": " + msg);
}

/// Overrides must be a flat object of "key.path": value (value not null).
void checkOverrides(const fs::path& path, const std::string& where, const json& o) {
  if (!o.is_object()) bad(path, where, "must be an object of \"key.path\": value, got " + o.dump());
  for (auto it = o.begin(); it != o.end(); ++it) {
    if (it.key().empty()) bad(path, where, "empty key");
    if (it.value().is_null()) bad(path, where + "." + it.key(), "value is null");
  }
}

}  // namespace

const std::vector<std::string>& knownMetrics() {
  static const std::vector<std::string> m = {"normal_rms", "tangential_rms", "force_rms", "normal_peak",
                                             "removed_volume", "rho_rms", "depth_rms", "surcharge_rms"};
  return m;
}

std::string setArgument(const std::string& key, const json& value) { return key + "=" + value.dump(); }

std::vector<std::string> Plan::runArgs(const RunSpec& run, const fs::path& out) const {
  // One thread per job: the pool (or Slurm) runs the jobs side by side.
  std::vector<std::string> a = {"run", scene.string(), "--out", out.string(), "--quiet", "--threads", "1"};
  if (!render) a.push_back("--no-render");
  for (auto it = run.overrides.begin(); it != run.overrides.end(); ++it) {
    a.push_back("--set");
    a.push_back(setArgument(it.key(), it.value()));
  }
  return a;
}

namespace {

/// Top-level keys, the base scene and the plain settings (set, repeats, render, timeout_s).
void parseHeader(const json& doc, const fs::path& path, Plan& p) {
  if (!doc.is_object()) throw PlanError(path.string() + ": a plan must be a JSON object");
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (!kPlanKeys.count(it.key()))
      bad(path, it.key(), "unknown plan key (known: name, description, scene, set, product, runs, repeats, "
                          "render, timeout_s, slurm, reference, metrics, pareto_time)");
  p.path = path;
  p.document = doc;
  if (!doc.contains("scene") || !doc["scene"].is_string()) bad(path, "scene", "missing or not a string");
  p.scene = fs::weakly_canonical(path.parent_path() / doc["scene"].get<std::string>());
  if (!fs::exists(p.scene)) bad(path, "scene", "no such file " + p.scene.string());
  if (fs::is_directory(p.scene))
    bad(path, "scene", p.scene.string() + " is a folder, not a scene file; name the scene's JSON file (relative to the plan)");
  if (doc.contains("set")) {
    checkOverrides(path, "set", doc["set"]);
    p.set = doc["set"];
  }
  if (doc.contains("repeats")) {
    // Compared as a double: get<int>() of a larger integer would wrap.
    if (!doc["repeats"].is_number_integer() || !(doc["repeats"].get<double>() >= 1.0) ||
        doc["repeats"].get<double>() > kMaxPlanRuns) {
      bad(path, "repeats", "must be an integer in [1, " + std::to_string(int(kMaxPlanRuns)) + "]");
    }
    p.repeats = doc["repeats"].get<int>();
  }
  if (doc.contains("render")) {
    if (!doc["render"].is_boolean()) bad(path, "render", "must be true or false");
    p.render = doc["render"].get<bool>();
  }
  if (doc.contains("timeout_s")) {
    if (!doc["timeout_s"].is_number() || !(doc["timeout_s"].get<double>() >= 0)) bad(path, "timeout_s", "must be a number >= 0");
    p.timeout_s = doc["timeout_s"].get<double>();
  }
}

/// The "slurm" object; each key keeps its default when absent.
void parseSlurm(const json& s, const fs::path& path, SlurmSettings& out) {
  if (!s.is_object()) bad(path, "slurm", "must be an object");
  for (auto it = s.begin(); it != s.end(); ++it)
    if (!kSlurmKeys.count(it.key())) bad(path, "slurm." + it.key(), "unknown key (known: time, mem, max_parallel, partition, extra)");
  // Every string goes into the sbatch script: a control character (a line break) would add a
  // line of its own there (a command on the node), so it is refused here, naming the key.
  auto line = [&](const std::string& key, const std::string& v) {
    if (const std::string why = controlCharacterProblem(v); !why.empty()) bad(path, key, quoted(v) + " " + why);
  };
  auto str = [&](const char* k, std::string& dst) {
    if (!s.contains(k)) return;
    if (!s[k].is_string()) bad(path, std::string("slurm.") + k, "must be a string");
    dst = s[k].get<std::string>();
    line(std::string("slurm.") + k, dst);
  };
  str("time", out.time);
  str("mem", out.mem);
  str("partition", out.partition);
  if (s.contains("max_parallel")) {
    // Compared as a double: get<int>() of a larger integer wrapped (2^32 + 1 became %1, 2^32
    // no limit, and 3e9 was refused as "must be an integer >= 0").
    const json& k = s["max_parallel"];
    if (!k.is_number_integer() || !(k.get<double>() >= 0.0) || k.get<double>() > double(kMaxSlurmArray)) {
      bad(path, "slurm.max_parallel",
          "must be an integer in [0, " + std::to_string(kMaxSlurmArray) + "] (0: no limit; no Slurm array has more than " +
              std::to_string(kMaxSlurmArray) + " tasks, Slurm's largest MaxArraySize), got " + k.dump());
    }
    out.max_parallel = k.get<int>();
  }
  if (s.contains("extra")) {
    if (!s["extra"].is_array()) bad(path, "slurm.extra", "must be a list of strings");
    for (const auto& l : s["extra"]) {
      if (!l.is_string()) bad(path, "slurm.extra", "must be a list of strings");
      line("slurm.extra[" + std::to_string(out.extra.size()) + "]", l.get<std::string>());
      out.extra.push_back(l.get<std::string>());
    }
  }
}

/// The study keys: metrics, pareto_time and reference (checked in that order).
void parseStudyKeys(const json& doc, const fs::path& path, Plan& p) {
  if (doc.contains("metrics")) {
    if (!doc["metrics"].is_array()) bad(path, "metrics", "must be a list");
    // An empty list was silently the default four, and a repeated name a repeated column.
    if (doc["metrics"].empty()) bad(path, "metrics", "is empty; leave it out for the default metrics, or name at least one");
    for (const auto& m : doc["metrics"]) {
      if (!m.is_string()) bad(path, "metrics", "entries must be strings");
      const std::string name = m.get<std::string>();
      bool known = false;
      for (const auto& k : knownMetrics()) known |= k == name;
      if (!known) bad(path, "metrics", "unknown metric '" + name + "'");
      if (std::find(p.metrics.begin(), p.metrics.end(), name) != p.metrics.end())
        bad(path, "metrics", "names '" + name + "' twice");
      p.metrics.push_back(name);
    }
  }
  if (doc.contains("pareto_time") && doc["pareto_time"] != "paper_scope" && doc["pareto_time"] != "total")
    bad(path, "pareto_time", "must be \"paper_scope\" or \"total\"");
  if (doc.contains("reference")) {
    const json& r = doc["reference"];
    if (!r.is_object() || r.size() != 1) bad(path, "reference", "must be one of {\"run\": {...}}, {\"path\": DIR}, {\"analytic\": \"flat_cut\"}");
    if (r.contains("run")) checkOverrides(path, "reference.run", r["run"]);
    else if (r.contains("path")) {
      if (!r["path"].is_string()) bad(path, "reference.path", "must be a string");
    } else if (r.contains("analytic")) {
      if (r["analytic"] != "flat_cut") bad(path, "reference.analytic", "only \"flat_cut\" is known");
    } else
      bad(path, "reference." + r.begin().key(), "unknown reference kind (run, path, analytic)");
    p.reference = r;
  }
}

/// Expand: every combination of `product`, then every entry of `runs` (not yet merged with `set`);
/// one empty combination when there are neither.
std::vector<json> expandCombos(const json& doc, const fs::path& path, int repeats) {
  // The run count before anything is expanded: the product's axes' sizes multiplied, plus
  // the listed runs (at least the one run of `set` alone), times the repeats.
  double product = 0.0;
  std::string sizes;
  if (doc.contains("product") && doc["product"].is_object()) {
    product = 1.0;
    for (auto it = doc["product"].begin(); it != doc["product"].end(); ++it) {
      if (!it.value().is_array()) continue;  // refused below, naming the axis
      product *= double(it.value().size());
      sizes += (sizes.empty() ? "" : " x ") + std::to_string(it.value().size());
    }
  }
  const double listed = doc.contains("runs") && doc["runs"].is_array() ? double(doc["runs"].size()) : 0.0;
  const double total = std::max(1.0, product + listed) * double(repeats);
  if (total > kMaxPlanRuns) {
    char n[32];
    std::snprintf(n, sizeof n, "%.0f", total);
    bad(path, product >= listed ? "product" : "runs",
        "the plan expands to " + std::string(n) + " runs (product " + (sizes.empty() ? "none" : sizes) + ", " +
            std::to_string(long(listed)) + " listed runs, repeats " + std::to_string(repeats) + "), more than " +
            std::to_string(long(kMaxPlanRuns)) + ": split it into several plans");
  }
  std::vector<json> combos;
  if (doc.contains("product")) {
    const json& prod = doc["product"];
    if (!prod.is_object()) bad(path, "product", "must be an object of \"key.path\": [values]");
    // An empty product is one combination, the empty one (the run of `set` alone), which a
    // plan that writes {} for "no axes" does not mean beside its runs: refused either way.
    if (prod.empty())
      bad(path, "product", "has no axes: it would add one run of `set` alone; give at least one axis, or leave product out");
    std::vector<json> acc = {json::object()};
    for (auto it = prod.begin(); it != prod.end(); ++it) {
      if (!it.value().is_array()) bad(path, "product." + it.key(), "an axis must be a list, got " + it.value().dump());
      if (it.value().empty()) bad(path, "product." + it.key(), "an axis must not be empty");
      std::vector<json> next;
      for (const auto& a : acc)
        for (const auto& v : it.value()) {
          if (v.is_null()) bad(path, "product." + it.key(), "null value");
          json c = a;
          c[it.key()] = v;
          next.push_back(c);
        }
      acc.swap(next);
    }
    combos = acc;
  }
  if (doc.contains("runs")) {
    if (!doc["runs"].is_array()) bad(path, "runs", "must be a list of override objects");
    for (size_t i = 0; i < doc["runs"].size(); ++i) {
      checkOverrides(path, "runs[" + std::to_string(i) + "]", doc["runs"][i]);
      combos.push_back(doc["runs"][i]);
    }
  }
  if (combos.empty()) combos.push_back(json::object());
  return combos;
}

/// Append combination `c` over `set`, `repeats` times (a reference-only run once, and not at all
/// when it already is one of the runs).
/// `ids`: those of p.runs (a set: the check for two runs with the same overrides is linear).
void addRun(Plan& p, const fs::path& path, const json& c, bool reference_only, std::unordered_set<std::string>& ids) {
  json o = p.set;
  for (auto it = c.begin(); it != c.end(); ++it) o[it.key()] = it.value();
  for (int r = 0; r < p.repeats; ++r) {
    RunSpec s;
    s.overrides = o;
    s.repeat = r;
    s.id = runId(o, r, p.repeats);
    s.reference_only = reference_only;
    if (!ids.insert(s.id).second) {
      if (reference_only) return;  // the reference is already one of the runs
      bad(path, "runs", "two runs with the same overrides " + o.dump());
    }
    s.index = int(p.runs.size());
    p.runs.push_back(std::move(s));
    if (reference_only) return;  // the reference is run once
  }
}

/// The run's scene hash: FNV-1a of its resolved scene and, after it, of the bytes of each file
/// the scene reads (a heightmap or OBJ terrain, an OBJ tool). The resolved scene holds an
/// asset's path only: a heightmap edited between a batch and its --resume was resumed as
/// complete, its forces those of the old ground.
std::string sceneHash(const Scene& sc) {
  std::string text = resolvedJson(sc).dump();
  auto asset = [&](const std::string& file) { text += "\n" + file + " " + fileHash(file); };
  if (sc.terrain.type == TerrainType::Heightmap || sc.terrain.type == TerrainType::Mesh) asset(sc.terrain.path);
  if (const MeshShape* m = sc.tool.shape.mesh()) asset(m->path);
  return hex64(fnv1a64(text));
}

/// Resolve every run's scene: a bad override marks that run invalid instead of failing the plan.
void validateScenes(Plan& p, const fs::path& path) {
  // Parse the base scene once; each run only re-applies its overrides.
  json base;
  try {
    base = readJsonFile(p.scene);
  } catch (const Error& e) {
    bad(path, "scene", e.what());
  }
  std::unordered_map<std::string, const RunSpec*> hashes;  // scene hash # repeat -> its first run
  for (auto& r : p.runs) {
    std::vector<std::string> sets;
    for (auto it = r.overrides.begin(); it != r.overrides.end(); ++it) sets.push_back(setArgument(it.key(), it.value()));
    Scene sc;
    try {
      sc = loadSceneJson(base, p.scene.parent_path().string(), sets);
      r.scene_hash = sceneHash(sc);
    } catch (const std::exception& e) {
      // Every run is judged against the reference: one that cannot run refuses the plan
      // before anything runs (the other runs used to run first, then the study failed).
      if (r.reference_only) bad(path, "reference.run", std::string(e.what()));
      r.valid = false;
      r.error = "run " + r.id + " " + r.overrides.dump() + ": " + e.what();
      continue;
    }
    // Two runs whose overrides differ only in their spelling (1 and 1.0, 1e3 and 1000, a key
    // set to its default beside the run without it) resolve to the same scene: the plan is
    // refused, as for two runs with the same overrides (the ids, formed from the overrides as
    // written, must stay as they are). A study's reference-only run may repeat a run.
    if (!r.reference_only) {
      const auto [it, fresh] = hashes.emplace(r.scene_hash + "#" + std::to_string(r.repeat), &r);
      if (!fresh)
        bad(path, "runs", "two runs resolve to the same scene: " + it->second->overrides.dump() + " (run " +
                              it->second->id + ") and " + r.overrides.dump() + " (run " + r.id +
                              "); their values differ only in how they are written");
    }
    // The analytic reference judges every run: a run it does not apply to would only fail
    // after the whole batch had run, so the plan is refused before anything runs.
    if (p.reference.is_object() && p.reference.contains("analytic")) {
      try {
        (void)analyticFlatCut(sc, {});
      } catch (const Error& e) {
        bad(path, "reference.analytic", std::string(e.what()) + " (run " + r.id + " " + r.overrides.dump() + ")");
      }
    }
  }
  // Every run invalid, and the base scene invalid by itself: the fault is the base scene's, not
  // the runs' (an unknown key in it made each run "invalid" and the batch exit 1, the file
  // never named). Overrides may mend a base scene, so this is checked only when none did.
  if (!p.runs.empty() && std::none_of(p.runs.begin(), p.runs.end(), [](const RunSpec& r) { return r.valid; })) {
    try {
      (void)loadSceneJson(base, p.scene.parent_path().string(), {});
    } catch (const std::exception& e) {
      bad(path, "scene", p.scene.string() + ": " + e.what() + " (no run's overrides make it valid)");
    }
  }
}

}  // namespace

Plan parsePlan(const json& doc, const fs::path& path_in, bool validate_scenes) {
  const fs::path path = fs::absolute(path_in);
  Plan p;
  parseHeader(doc, path, p);
  if (doc.contains("slurm")) parseSlurm(doc["slurm"], path, p.slurm);
  parseStudyKeys(doc, path, p);
  std::unordered_set<std::string> ids;
  for (const auto& c : expandCombos(doc, path, p.repeats)) addRun(p, path, c, false, ids);
  if (p.reference.is_object() && p.reference.contains("run")) addRun(p, path, p.reference["run"], true, ids);
  if (validate_scenes) validateScenes(p, path);
  return p;
}

Plan loadPlan(const fs::path& path, bool validate_scenes) {
  json doc;
  try {
    doc = readJsonFile(path);
  } catch (const Error& e) {
    throw PlanError(std::string("plan: ") + e.what());
  }
  return parsePlan(doc, path, validate_scenes);
}

}  // namespace terracut::batch
