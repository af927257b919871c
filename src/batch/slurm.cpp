#include "batch/slurm.h"

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <utility>

#include "batch/manifest.h"
#include "batch/pool.h"
#include "core/error.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terracut::batch {

namespace {

/// Run a shell command, capture stdout; returns the exit status (-1 when it could not start).
int capture(const std::string& cmd, std::string& out) {
  out.clear();
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string shellQuote(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

}  // namespace

std::string quoted(const std::string& text) {
  return nlohmann::json(text).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

namespace {

bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r'; }
bool isDigit(char c) { return c >= '0' && c <= '9'; }

}  // namespace

// Hand-written rather than std::regex: libstdc++'s regex draws -Wmaybe-uninitialized warnings
// from GCC 12 in the sanitizer builds (tools/sanitize.sh).
int parseMaxArraySize(const std::string& text) {
  // The first "MaxArraySize", optional white space, "=", optional white space and digits.
  static const std::string key = "MaxArraySize";
  for (size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
    size_t i = at + key.size();
    while (i < text.size() && isSpace(text[i])) ++i;
    if (i >= text.size() || text[i] != '=') continue;
    ++i;
    while (i < text.size() && isSpace(text[i])) ++i;
    size_t end = i;
    while (end < text.size() && isDigit(text[end])) ++end;
    // Slurm's own largest MaxArraySize bounds the value: more digits than that has (a
    // mangled configuration) made std::stoi throw, a bare "stoi" with exit 1.
    if (end > i) return end - i > 7 ? kMaxSlurmArray : std::min(std::stoi(text.substr(i, end - i)), kMaxSlurmArray);
  }
  return 0;
}

std::string parseSubmitJobId(const std::string& out) {
  // The first whole line (ended by a newline) that is digits, optionally followed by
  // ";cluster": sbatch may print warnings before it.
  for (size_t line = 0; line < out.size();) {
    const size_t end = out.find('\n', line);
    if (end == std::string::npos) break;
    size_t i = line;
    while (i < end && isDigit(out[i])) ++i;
    if (i > line && (i == end || out[i] == ';')) return out.substr(line, i - line);
    line = end + 1;
  }
  return "";
}

int queryMaxArraySize(bool* from_cluster) {
  std::string out;
  const int st = capture("scontrol show config 2>/dev/null", out);
  const int n = st == 0 ? parseMaxArraySize(out) : 0;
  if (from_cluster) *from_cluster = n > 0;
  return n > 0 ? n : kDefaultMaxArraySize;
}

ArrayLayout arrayLayout(int runs, int max_array_size) {
  if (max_array_size < 1) throw Error("MaxArraySize must be >= 1, got " + std::to_string(max_array_size));
  ArrayLayout l;
  l.runs = runs;
  if (runs <= 0) return l;
  // Indices must stay below MaxArraySize: beyond it, several runs per task.
  l.runs_per_task = (runs + max_array_size - 1) / max_array_size;
  l.tasks = (runs + l.runs_per_task - 1) / l.runs_per_task;
  return l;
}

std::string controlCharacterProblem(const std::string& text) {
  for (size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c != 0x7f) continue;
    std::string what;
    if (c == '\n') what = "a line break (\\n)";
    else if (c == '\r') what = "a carriage return (\\r)";
    else if (c == '\t') what = "a tab (\\t)";
    else if (c == 0) what = "a NUL byte (\\u0000)";
    else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", unsigned(c));
      what = std::string("the control character ") + hex;
    }
    return "holds " + what + " at character " + std::to_string(i + 1) +
           ": control characters cannot go into the sbatch script (a line break would end the #SBATCH line and "
           "start one that runs as a command, and sbatch ignores the #SBATCH lines after it); write the value on "
           "one line without them";
  }
  return "";
}

std::string sbatchPathProblem(const std::string& path) {
  if (path.find('\\') != std::string::npos)
    return "holds a backslash, which turns off Slurm's file name replacements (%A, %a) in #SBATCH --output";
  if (path.find_first_of("\n\r") != std::string::npos) return "holds a line break, which would end an #SBATCH line";
  if (const std::string why = controlCharacterProblem(path); !why.empty()) return why;
  return "";
}

std::string sbatchPatternText(const std::string& path) {
  if (const std::string why = sbatchPathProblem(path); !why.empty()) throw Error("the path " + path + " " + why);
  std::string o;
  for (char c : path) {
    if (c == '%') o += "%%";
    else if (c == '"') o += "\\\"";
    else o += c;
  }
  return o;
}

std::string sbatchScript(const fs::path& dir, const fs::path& binary, const ArrayLayout& layout,
                         const SlurmOptions& opt) {
  // Every value that goes into the script, checked at once (the commands refuse them earlier,
  // naming the plan key or the flag): one with a line break would add a line of its own.
  const std::pair<const char*, const std::string*> values[] = {
      {"slurm.time", &opt.settings.time}, {"slurm.mem", &opt.settings.mem}, {"slurm.partition", &opt.settings.partition}};
  for (const auto& [name, value] : values)
    if (const std::string why = controlCharacterProblem(*value); !why.empty())
      throw Error(std::string(name) + " " + quoted(*value) + " " + why);
  for (size_t i = 0; i < opt.settings.extra.size(); ++i)
    if (const std::string why = controlCharacterProblem(opt.settings.extra[i]); !why.empty())
      throw Error("slurm.extra[" + std::to_string(i) + "] " + quoted(opt.settings.extra[i]) + " " + why);
  for (const fs::path& p : {fs::absolute(dir), fs::absolute(binary)})
    if (const std::string why = controlCharacterProblem(p.string()); !why.empty())
      throw Error("the path " + p.string() + " " + why);
  const fs::path sd = fs::absolute(dir) / "slurm";
  std::ostringstream s;
  s << "#!/bin/bash\n";
  s << "#SBATCH --job-name=terracut-batch\n";
  s << "#SBATCH --array=0-" << (layout.tasks - 1);
  if (opt.settings.max_parallel > 0) s << '%' << opt.settings.max_parallel;
  s << "\n";
  s << "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n";
  if (!opt.settings.time.empty()) s << "#SBATCH --time=" << opt.settings.time << "\n";
  if (!opt.settings.mem.empty()) s << "#SBATCH --mem=" << opt.settings.mem << "\n";
  if (!opt.settings.partition.empty()) s << "#SBATCH --partition=" << opt.settings.partition << "\n";
  // In double quotes: a folder with spaces or quotes in its name (sbatch splits a directive at
  // spaces and reads quotes, and Slurm replaces %-sequences in the name: doubled).
  s << "#SBATCH --output=\"" << sbatchPatternText((sd / "task_").string()) << "%A_%a.log\"\n";
  for (const auto& e : opt.settings.extra) {
    // Pass through: a bare option becomes an #SBATCH line, a full "#SBATCH ..." stays as is.
    s << (e.rfind("#SBATCH", 0) == 0 ? e : "#SBATCH " + e) << "\n";
  }
  s << "# " << layout.runs << " runs in " << layout.tasks << " array tasks, " << layout.runs_per_task
    << " per task (written by terracut batch --slurm)\n";
  s << "set -e\n";
  s << "exec " << shellQuote(fs::absolute(binary).string()) << " batch task " << shellQuote(fs::absolute(dir).string())
    << " --task \"$SLURM_ARRAY_TASK_ID\"";
  if (opt.resume) s << " --resume";
  if (opt.timeout_s > 0) s << " --timeout " << opt.timeout_s;
  s << "\n";
  return s.str();
}

fs::path writeSbatch(const fs::path& dir, const json& batch, const SlurmOptions& opt, ArrayLayout* layout_out) {
  const ArrayLayout layout = arrayLayout(int(batch["runs"].size()), opt.max_array_size);
  if (layout.tasks == 0) throw Error("the plan has no runs to submit");
  fs::create_directories(dir / "slurm");
  const fs::path script = dir / "slurm" / "batch.sbatch";
  writeTextAtomic(script, sbatchScript(dir, batch["binary"].get<std::string>(), layout, opt));
  fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  writeTextAtomic(dir / "slurm" / "layout.json",
                  json({{"runs", layout.runs}, {"tasks", layout.tasks}, {"runs_per_task", layout.runs_per_task},
                        {"max_array_size", opt.max_array_size}})
                          .dump(1) +
                      "\n");
  if (layout_out) *layout_out = layout;
  return script;
}

std::string submit(const fs::path& script, bool wait) {
  std::string out;
  const std::string cmd = std::string("sbatch --parsable") + (wait ? " --wait" : "") + " " +
                          shellQuote(fs::absolute(script).string()) + " 2>&1";
  const int st = capture(cmd, out);
  // --parsable prints "jobid[;cluster]" first; with --wait sbatch exits with the job's worst code.
  const std::string job = parseSubmitJobId(out);
  if (!job.empty()) return job;
  throw Error("sbatch failed (exit " + std::to_string(st) + "): " + out);
}

std::string activeSlurmJob(const fs::path& dir) {
  std::ifstream in(dir / "slurm" / "job_id");
  std::string job;
  if (!in || !std::getline(in, job)) return "";
  // Written by `batch --slurm` from sbatch's output: digits only (parseSubmitJobId). Anything
  // else is not passed to a shell.
  if (job.empty() || job.size() > 20 || !std::all_of(job.begin(), job.end(), isDigit)) return "";
  std::string out;
  const int st = capture("squeue -h -j " + job + " -t PENDING,RUNNING,SUSPENDED,COMPLETING,CONFIGURING -o %i 2>/dev/null", out);
  if (st != 0) return "";  // no squeue (127), or a job it no longer knows (exit 1)
  return std::any_of(out.begin(), out.end(), isDigit) ? job : "";
}

TaskResult runTask(const fs::path& dir, int task, bool resume, double timeout_s) {
  // A folder the Slurm path did not prepare, or a task index outside its array, is bad usage
  // (PlanError, exit 2): both exited 1, a runtime failure, the first as "cannot read .../layout.json".
  const json batch = readBatchJson(dir);
  const fs::path layout_path = dir / "slurm" / "layout.json";
  std::error_code ec;
  if (!fs::is_regular_file(layout_path, ec))
    throw PlanError(dir.string() + " is a batch folder without slurm/layout.json: its batch was not prepared for Slurm; "
                    "`terracut batch PLAN --out DIR --slurm` (with --dry-run: only the script) writes it");
  json layout;
  try {
    layout = readJsonFile(layout_path);
  } catch (const Error& e) {
    throw PlanError(e.what());
  }
  const int per = layout.value("runs_per_task", 0);
  const int n = int(batch["runs"].size());
  if (per < 1) throw PlanError(layout_path.string() + ": no runs_per_task >= 1; rerun `terracut batch PLAN --out DIR --slurm`");
  if (task < 0 || double(task) * per >= n)
    throw PlanError("--task " + std::to_string(task) + " is outside the array: " + std::to_string(n) + " runs, " +
                    std::to_string(per) + " per task, so tasks 0 to " + std::to_string((n + per - 1) / per - 1));
  const char* job = std::getenv("SLURM_ARRAY_JOB_ID");
  const char* tid = std::getenv("SLURM_ARRAY_TASK_ID");
  const json slurm = {{"job_id", job ? job : ""}, {"task_id", tid ? tid : std::to_string(task)}};
  TaskResult res;
  // SIGTERM (Slurm's at the time limit, scancel's, a kill) or SIGINT: the running run is
  // stopped with its process group, no further run starts (executeRun).
  StopSignals signals;
  // One line per run on stderr, the task's Slurm log (task_<job>_<task>.log): the log was
  // empty, also when a run had failed and the task exited 1.
  const std::string who = "batch task " + std::to_string(task) + ": ";
  for (int i = task * per; i < std::min(n, (task + 1) * per); ++i) {
    const json& br = batch["runs"][size_t(i)];
    const std::string id = br["id"];
    if (!br["valid"].get<bool>()) {  // recorded as failed by collect from batch.json
      std::fprintf(stderr, "%sinvalid, not run: %s\n", who.c_str(), br.value("error", "").c_str());  // "run <id> ..."
      ++res.bad;  // exit 1, as the local pool's for an invalid run (it exited 0 until 2026-12-25)
      continue;
    }
    if (resume && runComplete(dir, id, br["scene_hash"], batch["binary_hash"], batch.value("render", false))) {
      std::fprintf(stderr, "%srun %s already complete (resume)\n", who.c_str(), id.c_str());
      continue;
    }
    if (StopSignals::requested()) {
      res.stopped = true;
      break;
    }
    const RunRecord r = executeRun(dir, batch, i, timeout_s, slurm, &res.stopped);
    if (res.stopped) break;
    if (r.status != "ok") ++res.bad;
    std::fprintf(stderr, "%srun %s %s in %.1f s%s%s\n", who.c_str(), id.c_str(), r.status.c_str(), r.wall_s,
                 r.error.empty() ? "" : ": ", r.error.c_str());
  }
  return res;
}

}  // namespace terracut::batch
