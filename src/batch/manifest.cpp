#include "batch/manifest.h"

#include <cmath>
#include <limits>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_read.h"
#include "core/file_write.h"
#include "scene/json_text_check.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terracut::batch {

void writeTextAtomic(const fs::path& path, const std::string& text) {
  // core/file_write.h: a failure (a full disk, a quota) names the file and the OS's reason,
  // is a runtime failure (OutputError, exit 1), and leaves no temporary behind.
  writeFileAtomic(path, text);
}

json readJsonFile(const fs::path& path) {
  // A folder opens as a stream and reads as nothing: "not valid JSON ... unexpected end of input".
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(path.string() + " is a folder, not a JSON file");
  // Not a device (a plan or scene of /dev/zero was read until std::bad_alloc) nor a FIFO
  // (blocked until killed); forces.json of 10^7 steps is some 10 GB, so no smaller bound here.
  const std::string text = readRegularFile(path, std::numeric_limits<std::uintmax_t>::max(), "JSON file");
  // Nesting beyond kMaxJsonDepth: the parsed document's copies recurse (a plan nested 200,000
  // deep crashed the batch with SIGSEGV; 20,000 deep wrote a 400 MB batch.json).
  try {
    checkJsonText(text, path.string());
  } catch (const SceneError& e) {
    throw Error(e.what());  // names the file, the line and the column
  }
  try {
    return json::parse(text);
  } catch (const std::exception& e) {
    throw Error(path.string() + ": not valid JSON: " + e.what());
  }
}

json toJson(const RunRecord& r) {
  json j = {{"id", r.id},           {"status", r.status},         {"exit_code", r.exit_code},
            {"error", r.error},     {"wall_s", r.wall_s},         {"peak_rss_mb", r.peak_rss_mb},
            {"scene_hash", r.scene_hash}, {"binary_hash", r.binary_hash}, {"render", r.render}};
  if (!r.slurm.is_null()) j["slurm"] = r.slurm;
  return j;
}

RunRecord recordFromJson(const json& j) {
  RunRecord r;
  r.id = j.value("id", "");
  r.status = j.value("status", "");
  r.exit_code = j.value("exit_code", 0);
  r.error = j.value("error", "");
  r.wall_s = j.value("wall_s", 0.0);
  r.peak_rss_mb = j.value("peak_rss_mb", 0.0);
  r.scene_hash = j.value("scene_hash", "");
  r.binary_hash = j.value("binary_hash", "");
  r.render = j.value("render", false);
  if (j.contains("slurm")) r.slurm = j["slurm"];
  return r;
}

fs::path runDir(const fs::path& dir, const std::string& id) { return dir / "runs" / id; }
fs::path recordPath(const fs::path& dir, const std::string& id) { return runDir(dir, id) / "batch_run.json"; }

std::optional<RunRecord> readRecord(const fs::path& dir, const std::string& id) {
  const fs::path p = recordPath(dir, id);
  if (!fs::exists(p)) return std::nullopt;
  try {
    return recordFromJson(readJsonFile(p));
  } catch (const std::exception&) {
    return std::nullopt;  // a torn or foreign file: the run counts as not done
  }
}

void writeRecord(const fs::path& dir, const RunRecord& r) {
  fs::create_directories(runDir(dir, r.id));
  writeTextAtomic(recordPath(dir, r.id), toJson(r).dump(2) + "\n");
}

json batchJson(const Plan& plan, const fs::path& binary, const std::string& binary_hash) {
  json runs = json::array();
  for (const auto& r : plan.runs) {
    json j = {{"index", r.index}, {"id", r.id}, {"overrides", r.overrides}, {"repeat", r.repeat},
              {"valid", r.valid}, {"error", r.error}, {"scene_hash", r.scene_hash},
              {"args", plan.runArgs(r, fs::path("RUN_DIR"))}};
    if (r.reference_only) j["reference_only"] = true;
    runs.push_back(std::move(j));
  }
  return {{"plan", plan.document},   {"plan_path", plan.path.string()}, {"scene", plan.scene.string()},
          {"binary", binary.string()}, {"binary_hash", binary_hash},    {"render", plan.render},
          {"timeout_s", plan.timeout_s}, {"runs", runs}};
}

void writeBatchJson(const fs::path& dir, const json& batch) {
  fs::create_directories(dir);
  writeTextAtomic(dir / "batch.json", batch.dump(1) + "\n");
}

json readBatchJson(const fs::path& dir) {
  // The folder is the user's argument (collect, --report-only): one that is not a batch folder
  // is bad input (PlanError: exit 2), named with what is wrong.
  const fs::path p = dir / "batch.json";
  if (!fs::exists(p)) throw PlanError(dir.string() + " is not a batch folder (no batch.json)");
  json b;
  try {
    b = readJsonFile(p);
  } catch (const Error& e) {
    throw PlanError(e.what());
  }
  if (!b.is_object() || !b.contains("runs") || !b["runs"].is_array())
    throw PlanError(p.string() + ": not a batch.json written by terracut batch (no \"runs\" list)");
  // What the pool, the Slurm tasks, collect and the study read of it without further checks
  // (a const operator[] of a missing key is undefined behaviour in nlohmann::json: a hand-edited
  // file without "valid" read as null in one command and as a number in another).
  auto need = [&](const json& obj, const char* key, bool (json::*is)() const noexcept, const char* type,
                  const std::string& where) {
    if (!obj.contains(key) || !(obj[key].*is)())
      throw PlanError(p.string() + ": " + where + "\"" + key + "\" must be " + type +
                      " (a batch.json written by terracut batch)");
  };
  need(b, "binary", &json::is_string, "a string", "");
  need(b, "binary_hash", &json::is_string, "a string", "");
  for (size_t i = 0; i < b["runs"].size(); ++i) {
    const json& r = b["runs"][i];
    const std::string where = "runs[" + std::to_string(i) + "].";
    if (!r.is_object()) throw PlanError(p.string() + ": runs[" + std::to_string(i) + "] must be an object");
    need(r, "id", &json::is_string, "a string", where);
    need(r, "valid", &json::is_boolean, "true or false", where);
    need(r, "index", &json::is_number_integer, "an integer", where);
    if (r["index"].get<long long>() != (long long)i)
      throw PlanError(p.string() + ": " + where + "\"index\" is " + r["index"].dump() + ", not its place " + std::to_string(i));
    if (r["valid"].get<bool>()) {
      need(r, "scene_hash", &json::is_string, "a string", where);
      need(r, "args", &json::is_array, "an array", where);
      for (const json& a : r["args"])
        if (!a.is_string()) throw PlanError(p.string() + ": " + where + "\"args\" must hold strings");
    }
  }
  return b;
}

bool runComplete(const fs::path& dir, const std::string& id, const std::string& scene_hash,
                 const std::string& binary_hash, bool render) {
  // `render` is passed as --no-render, outside the resolved scene and its hash: a plan turned
  // to "render": true resumed its runs as complete, without frames.
  const auto r = readRecord(dir, id);
  if (!r || r->status != "ok" || r->scene_hash != scene_hash || r->binary_hash != binary_hash || r->render != render)
    return false;
  const fs::path d = runDir(dir, id);
  for (const char* f : {"forces.json", "summary.json", "scene.resolved.json", "timings.json"})
    if (!fs::exists(d / f)) return false;
  // Outputs collect cannot read (cut short, a NaN written in by hand) are redone: counted
  // complete, such a run stayed failed through every --resume.
  try {
    (void)runMetrics(d);
  } catch (const std::exception&) {
    return false;
  }
  return true;
}

json runMetrics(const fs::path& run_dir) {
  json m = json::object();
  const json summary = readJsonFile(run_dir / "summary.json");
  if (!summary.is_object()) throw Error((run_dir / "summary.json").string() + ": not a JSON object");
  m["steps"] = summary.value("steps", 0);
  m["paper_scope_ms_per_step"] = summary.value("paper_scope_median_ms", 0.0);
  double total = 0.0;
  if (summary.contains("phases"))
    for (const auto& ph : summary["phases"]) total += ph.value("mean_ms", 0.0);
  m["total_ms_per_step"] = total;
  m["volume_budget_error"] = summary.contains("volume") ? summary["volume"].value("budget_max_relative_error", 0.0) : 0.0;
  const json forces = readJsonFile(run_dir / "forces.json");
  if (!forces.is_object() || !forces.contains("steps") || !forces["steps"].is_array())
    throw Error((run_dir / "forces.json").string() + ": no \"steps\" list");
  double peak = 0.0;
  for (const auto& s : forces["steps"]) {
    if (!s.is_object() || !s.contains("fee") || !s["fee"].is_object() || !s["fee"].contains("normal") ||
        !s["fee"]["normal"].is_number())
      throw Error((run_dir / "forces.json").string() + ": a step without a number fee.normal");
    peak = std::max(peak, std::abs(s["fee"]["normal"].get<double>()));
  }
  m["normal_peak"] = peak;
  return m;
}

namespace {
std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) {
    if (c == '"') o += '"';
    o += c == '\n' ? ' ' : c;
  }
  return o + "\"";
}
std::string num(const json& v) {
  if (v.is_null()) return "";
  std::ostringstream s;
  s.precision(10);
  s << v.get<double>();
  return s.str();
}
}  // namespace

json collect(const fs::path& dir) {
  json manifest = buildManifest(dir);
  writeManifest(dir, manifest);
  return manifest;
}

json buildManifest(const fs::path& dir) {
  const json batch = readBatchJson(dir);
  json runs = json::array();
  for (const auto& br : batch["runs"]) {
    const std::string id = br["id"];
    json e = {{"id", id}, {"overrides", br.value("overrides", json::object())}};
    if (br.value("reference_only", false)) e["reference_only"] = true;
    if (!br["valid"].get<bool>()) {
      e.update({{"status", "failed"}, {"exit_code", 2}, {"error", br.value("error", "")}, {"wall_s", 0.0},
                {"peak_rss_mb", 0.0}, {"metrics", json::object()}});
    } else if (auto rec = readRecord(dir, id)) {
      e.update({{"status", rec->status}, {"exit_code", rec->exit_code}, {"error", rec->error},
                {"wall_s", rec->wall_s}, {"peak_rss_mb", rec->peak_rss_mb}, {"metrics", json::object()}});
      if (!rec->slurm.is_null()) e["slurm"] = rec->slurm;
      if (rec->status == "ok") {
        try {
          e["metrics"] = runMetrics(runDir(dir, id));
        } catch (const std::exception& ex) {
          e["status"] = "failed";
          e["error"] = std::string("outputs unreadable: ") + ex.what();
        }
      }
    } else {
      e.update({{"status", "pending"}, {"exit_code", nullptr}, {"error", ""}, {"wall_s", nullptr},
                {"peak_rss_mb", nullptr}, {"metrics", json::object()}});
    }
    runs.push_back(std::move(e));
  }
  return {{"plan", batch.value("plan", json::object())}, {"plan_path", batch.value("plan_path", "")},
          {"binary_hash", batch["binary_hash"]}, {"runs", runs}};
}

void writeManifest(const fs::path& dir, const json& manifest) {
  const json& runs = manifest["runs"];
  writeTextAtomic(dir / "manifest.json", manifest.dump(1) + "\n");

  std::ostringstream csv;
  csv << "id,overrides,status,exit_code,error,wall_s,peak_rss_mb,paper_scope_ms_per_step,total_ms_per_step,"
         "normal_peak_N,volume_budget_error,slurm_job_id,slurm_task_id\n";
  for (const auto& e : runs) {
    const json& m = e["metrics"];
    auto metric = [&](const char* k) { return m.contains(k) ? num(m[k]) : std::string(); };
    csv << csvField(e["id"]) << ',' << csvField(e["overrides"].dump()) << ',' << e["status"].get<std::string>() << ','
        << (e["exit_code"].is_null() ? "" : std::to_string(e["exit_code"].get<int>())) << ','
        << csvField(e["error"].get<std::string>()) << ',' << num(e["wall_s"]) << ',' << num(e["peak_rss_mb"]) << ','
        << metric("paper_scope_ms_per_step") << ',' << metric("total_ms_per_step") << ',' << metric("normal_peak")
        << ',' << metric("volume_budget_error") << ','
        << (e.contains("slurm") ? e["slurm"].value("job_id", "") : "") << ','
        << (e.contains("slurm") ? e["slurm"].value("task_id", "") : "") << '\n';
  }
  writeTextAtomic(dir / "manifest.csv", csv.str());
}

}  // namespace terracut::batch
