// terracut run SCENE.json --out DIR [--set key.path=value ...] [--no-render] [--slices]
//              [--quiet] [--overwrite] [--max-memory SIZE] [--threads N]
// Steps a scene and writes forces.json, summary.json, scene.resolved.json, timings.json and
// (unless --no-render or render.enabled is false) frames/frame_%05d.png into DIR.
// Before the first step: the scene is validated, its memory estimated against --max-memory
// (sim/memory_estimate.h) and DIR checked (app/output_dir.h); the outputs appear in DIR in
// one rename at the end, or not at all (also on SIGINT/SIGTERM: exit 130/143).
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "app/cli_support.h"
#include "app/commands.h"
#include "app/frame_writer.h"
#include "app/output_dir.h"
#include "core/error.h"
#include "core/file_read.h"
#include "scene/scene.h"
#include "sim/memory_estimate.h"
#include "sim/simulation.h"
#include "sim/step_log.h"
#include "sim/timing.h"

namespace terracut::app {

namespace {

struct RunArgs {
  std::string scene_path, out_dir, max_memory;
  bool max_memory_given = false;  ///< --max-memory on the command line (an empty SIZE is an error, not the default)
  std::vector<std::string> overrides;
  bool no_render = false, slices = false, quiet = false, overwrite = false;
  int threads = 0;  ///< 0: 2 where the machine has at least 2 hardware threads, else 1
};

int resolvedThreads(int asked) {
  if (asked != 0) return asked;
  return std::thread::hardware_concurrency() >= 2 ? 2 : 1;
}

// The signal that asked the run to stop (0: none). The handler only stores it; the step
// loop checks it between steps and unwinds, so the staging folder is removed by its
// destructor and DIR stays untouched. A second signal gets the default action.
volatile std::sig_atomic_t g_stop_signal = 0;

void onStopSignal(int sig) {
  g_stop_signal = sig;
  std::signal(sig, SIG_DFL);
}

class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    old_int_ = std::signal(SIGINT, onStopSignal);
    old_term_ = std::signal(SIGTERM, onStopSignal);
  }
  ~StopSignals() {
    std::signal(SIGINT, old_int_);
    std::signal(SIGTERM, old_term_);
  }

 private:
  void (*old_int_)(int) = SIG_DFL;
  void (*old_term_)(int) = SIG_DFL;
};

/// Progress on stderr: a live line on a terminal, a line every 10% otherwise.
class Progress {
 public:
  Progress(long long total, bool quiet) : total_(total), quiet_(quiet), tty_(::isatty(2)) {}
  void update(long long done, double sim_t) {
    if (quiet_ || total_ <= 0) return;
    const double wall = clock_.ms() / 1000.0;
    const int pct = int(100.0 * double(done) / double(total_));
    if (tty_) {
      if (wall - last_ < 0.25 && done != total_) return;
      last_ = wall;
      std::fprintf(stderr, "\r  step %lld/%lld  t = %.2f s  %3d%%  %.1f s elapsed", done, total_, sim_t, pct, wall);
      if (done == total_) std::fprintf(stderr, "\n");
    } else if (pct / 10 != last_pct_ / 10 || done == total_) {
      last_pct_ = pct;
      std::fprintf(stderr, "  step %lld/%lld (%d%%), %.1f s elapsed\n", done, total_, pct, wall);
    }
  }

 private:
  long long total_;
  bool quiet_, tty_;
  Stopwatch clock_;
  double last_ = -1.0;
  int last_pct_ = 0;
};

/// The run replaces DIR whole when it ends: a scene file or an asset inside DIR (a scene kept
/// beside the outputs of its last run) would be deleted by it. Refused, naming the file.
void checkInputsOutside(const Scene& scene, const std::string& out_dir) {
  // liesInside uses the non-throwing overloads only: fs::absolute("") threw "filesystem error:
  // cannot make absolute path" (exit 1) before OutputDir could refuse the empty --out (exit 2).
  if (out_dir.empty()) return;  // OutputDir refuses it, naming --out
  auto inside = [&](const std::string& p) { return liesInside(out_dir, p); };
  static const std::string none;
  const std::pair<const char*, const std::string*> inputs[] = {
      {"the scene file", &scene.source_path},
      {"terrain.path", &scene.terrain.path},
      {"tool.shape.path", scene.tool.shape.mesh() ? &scene.tool.shape.mesh()->path : &none}};
  for (const auto& [what, path] : inputs)
    if (inside(*path))
      throw Error(std::string(what) + " " + *path + " lies inside --out " + out_dir +
                  ", which the run replaces whole when it ends: move it out, or give another --out");
}

/// The run: 0, or 130/143 when interrupted. Bad input throws Error (exit 2) before DIR is
/// touched; an output the file system does not take throws OutputError (exit 1).
int runScene(const RunArgs& a) {
  StopSignals signals;  // from the start: a signal during loading also leaves DIR untouched
  const Scene scene = loadScene(a.scene_path, a.overrides);
  const bool render = scene.render.enabled && !a.no_render;
  const std::int64_t steps = scene.stepCount();

  // Resources before anything large is allocated.
  const double budget =
      a.max_memory_given ? parseBytes(a.max_memory, "--max-memory") : defaultMemoryBudget();
  const MemoryEstimate mem = estimateMemory(scene, a.slices, render);
  if (mem.total() > budget) {
    throw Error(a.scene_path + ": the run needs an estimated " + formatBytes(mem.total()) + ", more than --max-memory " +
                formatBytes(budget) + (a.max_memory_given ? "" : " (half the physical memory)") + ":\n" +
                mem.table() + "  (coarsen grid.dx, shrink grid.min/max, raise dt, use a smaller heightmap image or mesh, or give a larger "
                "--max-memory)");
  }

  // The output folder before the first step: a bad --out fails now, not after the run.
  checkInputsOutside(scene, a.out_dir);
  OutputDir out(a.out_dir, a.overwrite);
  out.writeJson("scene.resolved.json", resolvedJson(scene), 2);

  SimulationOptions opt;
  opt.log_slices = a.slices;
  opt.need_mesh = render;
  opt.keep_records = false;  // streamed to forces.json below
  opt.threads = resolvedThreads(a.threads);
  if (!a.quiet)
    std::fprintf(stderr, "terracut: %s, %lld steps of %g s, estimated memory %s\n", scene.name.c_str(),
                 static_cast<long long>(steps), scene.dt, formatBytes(mem.total()).c_str());
  Simulation sim(scene, opt);
  std::unique_ptr<FrameWriter> frames;
  if (render) frames = std::make_unique<FrameWriter>(scene, out.staging() / "frames");

  // forces.json step by step; the meta block's step count is the run's (an interrupted run
  // leaves only the staging folder, which is discarded).
  StepLogWriter forces(out.staging() / "forces.json", sim.forcesMeta(sim.stepCount()));
  Progress progress(sim.stepCount(), a.quiet);
  std::vector<double> frame_ms;  // wall time per rendered frame [ms]
  if (frames) {
    Stopwatch sw;
    frames->write(sim);
    frame_ms.push_back(sw.ms());
  }
  while (!sim.done()) {
    if (g_stop_signal) break;
    sim.step();
    {
      Stopwatch sw;
      if (sim.lastRecord().contains("nonfinite_repaired")) {
        throw Error(a.scene_path + ": step " + std::to_string(sim.stepIndex()) +
                    " computed a non-finite force, torque or pose (an overflow); the inputs are too large for the "
                    "model (soil.c, soil.ca, soil.gamma, soil.k_sing, tool.motion.*): nothing was written");
      }
      forces.append(sim.lastRecord());
      sim.addExternalTime("log", sw.ms());  // the record's build is timed in step()
    }
    if (frames && sim.stepIndex() % scene.render.every == 0) {
      Stopwatch sw;
      frames->write(sim);
      frame_ms.push_back(sw.ms());
      sim.addExternalTime("render", frame_ms.back());
    }
    progress.update(sim.stepIndex(), sim.time());
  }
  if (g_stop_signal) {
    const int sig = g_stop_signal;
    std::fprintf(stderr, "terracut run: %s after step %d; %s left unchanged\n", sig == SIGINT ? "interrupted" : "terminated",
                 sim.stepIndex(), a.out_dir.c_str());
    return 128 + sig;  // the staging folder goes with `out`
  }

  forces.finish();
  out.writeJson("timings.json", sim.timingsJson(), -1);
  nlohmann::json summary = sim.summaryJson();
  summary["frames"] = frames ? frames->count() : 0;
  summary["memory_estimate_bytes"] = mem.total();
  summary["threads"] = opt.threads;
  if (!frame_ms.empty()) {
    // Per frame, not per step: the first frame includes shader compilation and uploads.
    summary["render_ms_per_frame"] = {{"median_ms", median(frame_ms)},
                                      {"max_ms", *std::max_element(frame_ms.begin(), frame_ms.end())},
                                      {"first_ms", frame_ms.front()},
                                      {"width", scene.render.width},
                                      {"height", scene.render.height}};
  }
  out.writeJson("summary.json", summary, 2);
  out.commit();
  if (!a.quiet) {
    std::fprintf(stderr, "terracut: wrote %s/{forces,summary,timings,scene.resolved}.json", a.out_dir.c_str());
    if (frames) std::fprintf(stderr, " and %d frames in %s/frames/", frames->count(), a.out_dir.c_str());
    std::fprintf(stderr, "\n");
  }
  return 0;
}

}  // namespace

void addRunCommand(CLI::App& root, int& exit_code) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = root.add_subcommand(
      "run",
      "Step a scene; write forces.json, summary.json, scene.resolved.json, timings.json and frames/ into DIR.");
  cmd->add_option("scene", args->scene_path, "scene file (JSON, docs/scene_keys.md)")->required();
  cmd->add_option("--out", args->out_dir,
                  "output folder; created, or replaced whole if a previous run wrote it (see --overwrite)")
      ->required();
  cmd->add_option("--set", args->overrides, "override a scene key, e.g. --set soil.phi_deg=30 (repeatable)")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  cmd->add_flag("--no-render", args->no_render, "do not write frames even if render.enabled is true");
  cmd->add_flag("--slices", args->slices, "log per-slice records in forces.json (cutting.log_slices)");
  cmd->add_flag("--quiet", args->quiet, "no progress output");
  cmd->add_flag("--overwrite", args->overwrite,
                "allow replacing a non-empty --out folder that terracut run did not write (its whole content)");
  cmd->add_option("--max-memory", args->max_memory,
                  std::string("refuse a scene whose estimated memory exceeds SIZE (e.g. 2G, 512MB; ") + kByteUnits +
                      "; default half the physical memory)")
      ->type_name("SIZE")
      ->each([args](const std::string&) { args->max_memory_given = true; });
  cmd->add_option("--threads", args->threads,
                  "threads for a step's parallel parts, 1 or 2 (default: 2 where the machine has 2 hardware "
                  "threads); results do not depend on it (docs/performance.md)")
      ->check(integerIn(1, 2))
      ->type_name("N");
  cmd->footer("Exit 0 ok, 2 bad input (the message names the key, flag or file; nothing is written), 1 runtime "
              "failure (e.g. an output that cannot be written: a full disk; the OS's reason is named, nothing is "
              "written to DIR), 130/143 interrupted by SIGINT/SIGTERM (DIR unchanged). Limits: docs/hostile_input.md.");
  cmd->callback([args, &exit_code] {
    runCommand("run", exit_code, [&] {
      try {
        return runScene(*args);
      } catch (const OutputError& e) {
        // The message names a file in the staging folder (.DIR.partial-PID): say what that
        // means for --out. The staged outputs are removed with the OutputDir.
        throw OutputError(std::string(e.what()) + "; nothing was written to --out " + args->out_dir +
                          " (check the free space and the permissions there, or give another --out)");
      }
    });
  });
}

}  // namespace terracut::app
