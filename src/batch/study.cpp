#include "batch/study.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "batch/manifest.h"
#include "batch/plan.h"
#include "batch/process.h"
#include "core/error.h"
#include "core/polygon2d.h"
#include "cutting/fee.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terracut::batch {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 57.29577951308232;
/// Relative errors below this are the level set's float round-off (2^-23 = 1.2e-7): the run is
/// exact there, and such points are left out of a fitted order (reported as at round-off).
constexpr double kRoundOff = 1e-7;

using Poly = Polygon2;  // polygon in the (x, z) plane (core/polygon2d.h)

double rms(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / double(v.size()));
}

/// Reference series value at time t (linear interpolation, held at the ends).
double at(const std::vector<double>& t, const std::vector<double>& v, double x) {
  if (t.empty()) return kNaN;
  if (x <= t.front()) return v.front();
  if (x >= t.back()) return v.back();
  const size_t i = size_t(std::upper_bound(t.begin(), t.end(), x) - t.begin());
  const double w = (x - t[i - 1]) / (t[i] - t[i - 1]);
  return v[i - 1] + w * (v[i] - v[i - 1]);
}

const std::vector<double>& seriesOf(const RunSeries& s, const std::string& metric) {
  if (metric == "normal_rms" || metric == "normal_peak") return s.normal;
  if (metric == "tangential_rms") return s.tangential;
  if (metric == "force_rms") return s.force;
  if (metric == "rho_rms") return s.rho_deg;
  if (metric == "depth_rms") return s.depth;
  if (metric == "surcharge_rms") return s.surcharge;
  if (metric == "removed_volume") return s.removed;
  throw Error("unknown study metric '" + metric + "'");
}

}  // namespace

RunSeries readSeries(const fs::path& run_dir) {
  const json f = readJsonFile(run_dir / "forces.json");
  RunSeries s;
  if (!f.is_object() || !f.contains("steps") || !f["steps"].is_array())
    throw Error((run_dir / "forces.json").string() + ": no \"steps\" list (not a terracut run's forces.json)");
  size_t n = 0;
  for (const auto& st : f["steps"]) {
    ++n;
    try {
      s.t.push_back(st.at("t"));
      const json& fee = st.at("fee");  // at(): a const operator[] of a missing key is undefined
      s.normal.push_back(fee.at("normal"));
      s.tangential.push_back(fee.at("tangential"));
      const auto& F = fee.at("force");
      s.force.push_back(std::sqrt(double(F.at(0)) * double(F.at(0)) + double(F.at(1)) * double(F.at(1)) + double(F.at(2)) * double(F.at(2))));
      s.rho_deg.push_back(fee.value("rho_mean_deg", 0.0));
      s.depth.push_back(fee.value("depth_mean", 0.0));
      s.surcharge.push_back(st.contains("surcharge") ? st.at("surcharge").value("Q_mean", 0.0) : 0.0);
      s.removed.push_back(st.at("volume").at("removed_total"));
    } catch (const json::exception& e) {
      throw Error((run_dir / "forces.json").string() + ": step record " + std::to_string(n) +
                  " lacks a field a study reads (t, fee.normal, fee.tangential, fee.force, volume.removed_total): " + e.what());
    }
  }
  return s;
}

// The figure script (tools/plot_study.py), found like the shaders: $TERRACUT_PLOT_STUDY, else
// <exe dir>/../share/terracut/plot_study.py (an install), else <exe dir>/plot_study.py (the
// build tree, where the build copies it). Empty when none exists.
fs::path defaultPlotScript() {
  if (const char* env = std::getenv("TERRACUT_PLOT_STUDY"); env && *env) return fs::path(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  for (const fs::path& p : {exe.parent_path() / ".." / "share" / "terracut" / "plot_study.py",
                            exe.parent_path() / "plot_study.py"})
    if (fs::is_regular_file(p, ec)) return p.lexically_normal();
  return {};
}

RunSeries analyticFlatCut(const Scene& sc, const std::vector<double>& t) {
  auto unfit = [&](const std::string& why) {
    throw Error("reference analytic flat_cut does not apply to scene '" + sc.name + "': " + why);
  };
  if (sc.terrain.type != TerrainType::Plane) unfit("terrain.type is not \"plane\"");
  if (!sc.tool.shape.plate()) unfit("tool.shape.type is not \"plate\"");
  if (sc.tool.motion.type != MotionType::Linear) unfit("tool.motion.type is not \"linear\"");
  if (sc.particles.enabled) unfit("particles.enabled is true (surcharge)");
  if (sc.tool.motion.angular_velocity.norm() > 0) unfit("tool.motion.angular_velocity is not zero");
  const Vec3 n = sc.tool.pose.normal.normalized();
  const Vec3 v = sc.tool.motion.velocity;
  if (std::abs(n.y()) > 1e-9 || std::abs(sc.tool.pose.width_axis.normalized().y()) < 1 - 1e-9)
    unfit("the plate is not square to the cut (tool.pose.width_axis must be +-y, normal in the x-z plane)");
  if (!(v.x() > 0) || std::abs(v.y()) > 1e-12 || std::abs(v.z()) > 1e-12 || !(n.x() > 0))
    unfit("the cut is not straight along +x with the plate facing it");
  const double h = sc.terrain.height;                          // ground level [m]
  const double depth = h - sc.tool.pose.position.z();          // tip depth [m]
  if (!(depth > 0)) unfit("the tip is not below the ground");
  const double rho = std::atan2(n.x(), n.z());                 // tool/soil angle [rad]
  const PlateShape& plate = *sc.tool.shape.plate();
  const double width = plate.width;                            // [m]
  const WedgeInput in{0.0, rho, depth, 0.0};
  const FeeResult r = solveFeeWithVelocity(sc.soil, in, Vec2(v.x(), 0.0), -1.0, sc.cutting.velocity_beta);
  const Vec2 f2 = width * toolForcePerWidth(r, in);            // [N] in (x, z)
  const Vec2 n2(n.x(), n.z());
  const Vec2 o(sc.tool.pose.position.x(), sc.tool.pose.position.z());
  RunSeries s;
  s.t = t;
  for (double ti : t) {
    s.normal.push_back(width * r.normal_per_width);
    s.tangential.push_back(width * r.tangential_per_width);
    s.force.push_back(f2.norm());
    s.rho_deg.push_back(rho * kRadToDeg);
    s.depth.push_back(depth);
    s.surcharge.push_back(0.0);
    // Volume swept by the section below the ground, translated by v t (paper Eq. 5's carve).
    Poly a = clipBelow(plateSection(o, n2, plate.length, plate.thickness), h);
    Poly b = clipBelow(plateSection(o + Vec2(v.x() * ti, 0.0), n2, plate.length, plate.thickness), h);
    a.insert(a.end(), b.begin(), b.end());
    s.removed.push_back(width * polygonArea(convexHull(a)));
  }
  return s;
}

double metricError(const std::string& metric, const RunSeries& run, const RunSeries& ref) {
  const std::vector<double>& x = seriesOf(run, metric);
  const std::vector<double>& y = seriesOf(ref, metric);
  if (x.empty() || y.empty()) return kNaN;
  if (metric == "normal_peak") {
    double px = 0, py = 0;
    for (double a : x) px = std::max(px, std::abs(a));
    for (double a : y) py = std::max(py, std::abs(a));
    return py > 0 ? std::abs(px - py) / py : kNaN;
  }
  if (metric == "removed_volume") {
    const double vr = at(ref.t, y, run.t.back());
    return vr > 0 ? std::abs(x.back() - vr) / vr : kNaN;
  }
  std::vector<double> d, r;
  for (size_t i = 0; i < x.size(); ++i) {
    const double yr = at(ref.t, y, run.t[i]);
    d.push_back(x[i] - yr);
    r.push_back(yr);
  }
  const double rr = rms(r);
  return rr > 0 ? rms(d) / rr : kNaN;
}

std::vector<size_t> paretoFront(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<size_t> front;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) continue;
    bool dominated = false;
    for (size_t j = 0; j < x.size() && !dominated; ++j) {
      if (j == i || !std::isfinite(x[j]) || !std::isfinite(y[j])) continue;
      dominated = x[j] <= x[i] && y[j] <= y[i] && (x[j] < x[i] || y[j] < y[i]);
    }
    if (!dominated) front.push_back(i);
  }
  return front;
}

double fittedOrder(const std::vector<double>& h, const std::vector<double>& err) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (size_t i = 0; i < h.size(); ++i) {
    if (!(h[i] > 0) || !(err[i] > 0) || !std::isfinite(err[i])) continue;
    const double lx = std::log(h[i]), ly = std::log(err[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
    ++n;
  }
  if (n < 2) return kNaN;
  const double den = n * sxx - sx * sx;
  return std::abs(den) < 1e-300 ? kNaN : (n * sxy - sx * sy) / den;
}

namespace {

json num(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

std::string fmt(double x, const char* f = "%.4g") {
  if (!std::isfinite(x)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

/// The study's reference as resolved from the plan.
struct Reference {
  RunSeries series;      ///< empty when analytic (computed per run, on that run's times)
  std::string id;        ///< the batch run that is the reference; empty otherwise
  json overrides;        ///< that run's overrides (its repeats share them)
  bool analytic = false;
  json desc;             ///< the plan's "reference", plus what it resolved to
};

/// The reference: one run of the batch, a finished run folder, or the analytic flat cut.
Reference resolveReference(const fs::path& dir, const json& batch, const json& manifest, const json& plan) {
  const json& refspec = plan["reference"];
  Reference ref;
  ref.desc = refspec;
  if (refspec.contains("run")) {
    for (const auto& r : manifest["runs"]) {
      json o = plan.value("set", json::object());
      for (auto it = refspec["run"].begin(); it != refspec["run"].end(); ++it) o[it.key()] = it.value();
      // With repeats, the first of the runs of these overrides (repeat 0); the others are its
      // repeats (scoreRuns keeps them off the Pareto front).
      if (r["overrides"] == o && ref.id.empty()) {
        ref.id = r["id"];
        ref.overrides = o;
      }
    }
    if (ref.id.empty()) throw Error("study: the reference run is not in the batch");
    for (const auto& r : manifest["runs"])
      if (r["id"] == ref.id && r["status"] != "ok")
        throw Error("study: the reference run " + ref.id + " did not finish ok: " + r["error"].get<std::string>());
    ref.series = readSeries(runDir(dir, ref.id));
    ref.desc["id"] = ref.id;
  } else if (refspec.contains("path")) {
    fs::path p = refspec["path"].get<std::string>();
    if (p.is_relative()) p = fs::path(batch["plan_path"].get<std::string>()).parent_path() / p;
    ref.series = readSeries(p);
    ref.desc["resolved_path"] = p.string();
  } else {
    ref.analytic = true;
  }
  return ref;
}

/// One row per run of the manifest: its errors against the reference, its cost, and whether it
/// is on the Pareto front of (ms per step, first metric's error). An analytic reference's
/// values are recorded in ref.desc from the first run.
json scoreRuns(const fs::path& dir, const json& manifest, const std::vector<std::string>& metrics,
               const std::string& pareto_time, Reference& ref) {
  json runs = json::array();
  std::vector<double> xs, ys;  // time per step [ms] (per pareto_time), first metric's error
  std::vector<size_t> rows;
  for (const auto& r : manifest["runs"]) {
    json e = {{"id", r["id"]}, {"overrides", r["overrides"]}, {"status", r["status"]}};
    if (r["status"] != "ok") {
      e["error"] = r["error"];
      runs.push_back(e);
      continue;
    }
    const fs::path rd = runDir(dir, r["id"]);
    const RunSeries s = readSeries(rd);
    RunSeries rs = ref.series;
    if (ref.analytic) {
      const Scene sc = loadSceneJson(readJsonFile(rd / "scene.resolved.json"), rd.string());
      rs = analyticFlatCut(sc, s.t);
      if (runs.empty()) {
        ref.desc["normal_N"] = rs.normal.empty() ? 0.0 : rs.normal.front();
        ref.desc["tangential_N"] = rs.tangential.empty() ? 0.0 : rs.tangential.front();
        ref.desc["removed_volume_m3"] = rs.removed.empty() ? 0.0 : rs.removed.back();
      }
    }
    json errs = json::object();
    for (const auto& m : metrics) errs[m] = num(metricError(m, s, rs));
    e["errors"] = errs;
    e["ms_per_step"] = {{"paper_scope", r["metrics"]["paper_scope_ms_per_step"]},
                        {"total", r["metrics"]["total_ms_per_step"]}};
    e["wall_s"] = r["wall_s"];
    const bool is_ref = !ref.id.empty() && r["id"] == ref.id;
    e["reference"] = is_ref;
    // Another repeat of the reference run: judged (its errors are the repeats' spread, 0 for a
    // deterministic run), but no candidate of the front, as the reference is not (it was
    // marked Pareto "yes" at 0.00 %).
    const bool ref_repeat = !is_ref && !ref.id.empty() && r["overrides"] == ref.overrides;
    if (ref_repeat) e["reference_repeat"] = true;
    if (!is_ref && !ref_repeat) {
      xs.push_back(r["metrics"][pareto_time == "total" ? "total_ms_per_step" : "paper_scope_ms_per_step"].get<double>());
      const json& y = errs[metrics.front()];
      ys.push_back(y.is_null() ? kNaN : y.get<double>());
      rows.push_back(runs.size());
    }
    e["pareto"] = false;
    runs.push_back(e);
  }
  for (size_t k : paretoFront(xs, ys)) runs[rows[k]]["pareto"] = true;
  return runs;
}

/// The default settings' place: a run whose value on every product axis is the base scene's.
void markDefaults(json& runs, const json& plan, const json& batch) {
  const json base = resolvedJson(loadScene(batch["scene"].get<std::string>()));
  for (auto& e : runs) {
    if (!e.contains("errors")) continue;
    bool is_default = true;
    for (auto ax = plan["product"].begin(); ax != plan["product"].end() && is_default; ++ax) {
      // A JSON pointer of the key's parts: '~' and '/' escaped (RFC 6901), or a key holding
      // them (which no scene has: its runs are invalid) threw a raw parse error after the batch.
      std::string ptr = "/";
      for (const char c : ax.key()) {
        if (c == '.') ptr += '/';
        else if (c == '~') ptr += "~0";
        else if (c == '/') ptr += "~1";
        else ptr += c;
      }
      const json::json_pointer jp(ptr);
      if (!base.contains(jp) || !e["overrides"].contains(ax.key())) {
        is_default = false;
        continue;
      }
      const json &b = base[jp], &v = e["overrides"][ax.key()];
      is_default = (b.is_number() && v.is_number()) ? std::abs(b.get<double>() - v.get<double>()) < 1e-12 : b == v;
    }
    e["default"] = is_default;
  }
}

/// Convergence: along every numeric axis of the product, the other axes held fixed.
json convergence(const json& runs, const json& plan, const std::vector<std::string>& metrics) {
  json conv = json::array();
  for (auto ax = plan["product"].begin(); ax != plan["product"].end(); ++ax) {
    bool numeric = ax.value().size() >= 2;
    for (const auto& v : ax.value()) numeric &= v.is_number() && v.get<double>() > 0;
    if (!numeric) continue;
    std::map<std::string, std::vector<size_t>> groups;  // other overrides -> rows
    for (size_t i = 0; i < runs.size(); ++i) {
      if (!runs[i].contains("errors") || runs[i].value("reference", false) || runs[i].value("reference_repeat", false))
        continue;
      if (!runs[i]["overrides"].contains(ax.key())) continue;
      json other = json::object();  // the other product axes' values (set's keys are common)
      for (auto k = plan["product"].begin(); k != plan["product"].end(); ++k)
        if (k.key() != ax.key() && runs[i]["overrides"].contains(k.key())) other[k.key()] = runs[i]["overrides"][k.key()];
      groups[other.dump()].push_back(i);
    }
    for (const auto& [other, idx] : groups) {
      if (idx.size() < 2) continue;
      for (const auto& m : metrics) {
        std::vector<double> h, err;
        json pts = json::array();
        int floor_count = 0;
        for (size_t i : idx) {
          const json& y = runs[i]["errors"][m];
          const double e = y.is_null() ? kNaN : y.get<double>();
          pts.push_back({runs[i]["overrides"][ax.key()].get<double>(), y, runs[i]["ms_per_step"]["paper_scope"]});
          // An undefined error (null: the reference is zero for this metric, e.g. the surcharge
          // without particles) is no point of the fit and none at round-off either; it was
          // counted as fitted ("- | 2 | 0" in study.md for two nulls).
          if (!std::isfinite(e)) continue;
          // Errors at the grid's float round-off are exact results, not points of a power law.
          if (e < kRoundOff) {
            ++floor_count;
            continue;
          }
          h.push_back(runs[i]["overrides"][ax.key()].get<double>());
          err.push_back(e);
        }
        conv.push_back({{"axis", ax.key()}, {"fixed", json::parse(other)}, {"metric", m},
                        {"order", num(fittedOrder(h, err))}, {"points_fitted", h.size()},
                        {"points_at_round_off", floor_count}, {"points", pts}});
      }
    }
  }
  return conv;
}

/// study.csv and study.md: one row per run (study.md also lists the fitted orders).
void writeTables(const fs::path& dir, const json& runs, const json& conv, const json& plan,
                 const std::vector<std::string>& metrics) {
  std::ostringstream csv, md;
  csv << "id,overrides,status";
  md << "| run | overrides | " ;
  for (const auto& m : metrics) {
    csv << ',' << m;
    md << m << " | ";
  }
  csv << ",paper_scope_ms_per_step,total_ms_per_step,pareto,reference\n";
  md << "ms/step (paper scope) | ms/step (total) | Pareto |\n|---|---|";
  for (size_t i = 0; i < metrics.size() + 3; ++i) md << "---|";
  md << "\n";
  for (const auto& e : runs) {
    std::string ov = e["overrides"].dump();
    std::string ovq = "\"";
    for (char c : ov) ovq += c == '"' ? std::string("\"\"") : std::string(1, c);
    ovq += "\"";
    csv << e["id"].get<std::string>() << ',' << ovq << ',' << e["status"].get<std::string>();
    std::string ov_md;
    const json set = plan.value("set", json::object());
    for (auto it = e["overrides"].begin(); it != e["overrides"].end(); ++it)
      if (!set.contains(it.key()) || set[it.key()] != it.value())  // set's keys are in every run
        ov_md += (ov_md.empty() ? "" : ", ") + it.key() + "=" + it.value().dump();
    md << "| " << e["id"].get<std::string>() << " | " << ov_md << " | ";
    if (!e.contains("errors")) {
      for (size_t i = 0; i < metrics.size(); ++i) csv << ',';
      csv << ",,,,\n";
      md << e["status"].get<std::string>() << " |";
      for (size_t i = 0; i < metrics.size() + 2; ++i) md << " |";
      md << "\n";
      continue;
    }
    for (const auto& m : metrics) {
      const json& y = e["errors"][m];
      csv << ',' << (y.is_null() ? "" : fmt(y.get<double>(), "%.6g"));
      md << (y.is_null() ? "-" : fmt(100.0 * y.get<double>(), "%.2f") + " %") << " | ";
    }
    const double ps = e["ms_per_step"]["paper_scope"], tot = e["ms_per_step"]["total"];  // [ms]
    csv << ',' << fmt(ps, "%.6g") << ',' << fmt(tot, "%.6g") << ',' << (e["pareto"].get<bool>() ? "true" : "false")
        << ',' << (e["reference"].get<bool>() ? "true" : "false") << '\n';
    md << fmt(ps, "%.2f") << " | " << fmt(tot, "%.2f") << " | "
       << (e["reference"].get<bool>()         ? "reference"
           : e.value("reference_repeat", false) ? "reference (repeat)"
           : e["pareto"].get<bool>()            ? "yes"
                                                : "")
       << (e.value("default", false) ? " (default settings)" : "") << " |\n";
  }
  if (!conv.empty()) {
    md << "\nFitted orders of convergence (err ~ C h^p, least squares in log-log over the points above the "
          "float round-off 1e-7):\n\n| axis | fixed | metric | order p | points fitted | points at round-off |\n"
          "|---|---|---|---|---|---|\n";
    for (const auto& c : conv)
      md << "| " << c["axis"].get<std::string>() << " | " << c["fixed"].dump() << " | " << c["metric"].get<std::string>()
         << " | " << (c["order"].is_null() ? "-" : fmt(c["order"].get<double>(), "%.2f")) << " | "
         << c["points_fitted"].get<int>() << " | " << c["points_at_round_off"].get<int>() << " |\n";
  }
  writeTextAtomic(dir / "study.csv", csv.str());
  writeTextAtomic(dir / "study.md", md.str());
}

/// Figures: the plot script (default tools/plot_study.py) run on the written study folder;
/// its failure fails the study, so a missing figure is never silent. The script runs without
/// a shell (fork + exec, its arguments as they are: a folder may have any name, quotes
/// included), its output in DIR/figures.log, which is removed when it succeeds and kept, and
/// named with the script's last line (a Python exception), when it fails.
void plotFigures(const fs::path& dir, const StudyOptions& opt) {
  fs::path script = opt.plot_script;
  if (script.empty()) script = defaultPlotScript();
  if (script.empty())
    throw Error("study figures: tools/plot_study.py not found: set TERRACUT_PLOT_STUDY, install terracut "
                "(<prefix>/share/terracut/plot_study.py) or run it from its build tree (<build>/plot_study.py)");
  const fs::path python = "/usr/bin/python3";
  const fs::path log = dir / "figures.log";
  const ChildResult r = reap(spawn(python, {script.string(), fs::absolute(dir).string()}, log));
  if (r.exit_code != 0) {
    std::ifstream in(log);
    std::string line, last;
    while (std::getline(in, line))
      if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
    throw Error("study figures: " + python.string() + " " + script.string() + " failed (exit " +
                std::to_string(r.exit_code) + ")" + (last.empty() ? "" : ": " + last) + "; its output is in " +
                log.string());
  }
  std::error_code ec;
  fs::remove(log, ec);
}

}  // namespace

void removeStudyOutputs(const fs::path& dir) {
  for (const char* f : {"study.json", "study.csv", "study.md", "pareto.png", "convergence.png", "figures.log"}) {
    std::error_code ec;
    fs::remove(dir / f, ec);
    if (ec) throw Error("study: cannot remove the earlier " + (dir / f).string() + ": " + ec.message());
  }
}

json buildStudy(const fs::path& dir, const StudyOptions& opt) {
  const json batch = readBatchJson(dir);  // a folder that is no batch folder keeps its files
  removeStudyOutputs(dir);
  const json manifest = collect(dir);
  const json& plan = opt.plan.is_object() ? opt.plan : batch["plan"];
  std::vector<std::string> metrics;
  if (plan.contains("metrics"))
    for (const auto& m : plan["metrics"]) metrics.push_back(m);
  if (metrics.empty()) metrics = {"normal_rms", "tangential_rms", "normal_peak", "removed_volume"};
  if (!plan.contains("reference")) throw PlanError("study: the plan has no \"reference\"");
  Reference ref = resolveReference(dir, batch, manifest, plan);

  // The Pareto figure's time: the paper's scope (carve + overlap + slope + fee) by default, or
  // every phase ("pareto_time": "total", e.g. when particles are what is studied).
  const std::string pareto_time = plan.value("pareto_time", "paper_scope");
  json runs = scoreRuns(dir, manifest, metrics, pareto_time, ref);
  if (plan.contains("product")) markDefaults(runs, plan, batch);
  const json conv = plan.contains("product") ? convergence(runs, plan, metrics) : json::array();

  json study = {{"reference", ref.desc}, {"metrics", metrics}, {"pareto_metric", metrics.front()}, {"pareto_time", pareto_time},
                {"runs", runs}, {"convergence", conv}};
  writeTextAtomic(dir / "study.json", study.dump(1) + "\n");
  writeTables(dir, runs, conv, plan, metrics);
  if (opt.figures) plotFigures(dir, opt);
  return study;
}

}  // namespace terracut::batch
