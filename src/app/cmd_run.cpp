// terracut run SCENE.json --out DIR [--set key.path=value ...] [--no-render] [--slices]
//              [--quiet]
// Steps a scene and writes forces.json, summary.json, scene.resolved.json, timings.json and
// (unless --no-render or render.enabled is false) frames/frame_%05d.png into DIR.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <unistd.h>
#include <vector>

#include "app/commands.h"
#include "app/frame_writer.h"
#include "app/output_dir.h"
#include "core/error.h"
#include "scene/scene.h"
#include "sim/simulation.h"
#include "sim/step_log.h"
#include "sim/timing.h"

namespace terracut::app {

namespace {

void runUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: terracut run SCENE.json --out DIR [--set key.path=value ...] [--no-render]\n"
               "                    [--slices] [--quiet]\n"
               "  --out DIR      output folder (created; files in it are replaced)\n"
               "  --set K=V      override a scene key, e.g. --set soil.phi_deg=30 (repeatable)\n"
               "  --no-render    do not write frames even if render.enabled is true\n"
               "  --slices       log per-slice records in forces.json (cutting.log_slices)\n"
               "  --quiet        no progress output\n");
}

/// Progress on stderr: a live line on a terminal, a line every 10% otherwise.
class Progress {
 public:
  Progress(int total, bool quiet) : total_(total), quiet_(quiet), tty_(::isatty(2)) {}
  void update(int done, double sim_t) {
    if (quiet_ || total_ <= 0) return;
    const double wall = clock_.ms() / 1000.0;
    const int pct = int(100.0 * done / total_);
    if (tty_) {
      if (wall - last_ < 0.25 && done != total_) return;
      last_ = wall;
      std::fprintf(stderr, "\r  step %d/%d  t = %.2f s  %3d%%  %.1f s elapsed", done, total_, sim_t, pct, wall);
      if (done == total_) std::fprintf(stderr, "\n");
    } else if (pct / 10 != last_pct_ / 10 || done == total_) {
      last_pct_ = pct;
      std::fprintf(stderr, "  step %d/%d (%d%%), %.1f s elapsed\n", done, total_, pct, wall);
    }
  }

 private:
  int total_;
  bool quiet_, tty_;
  Stopwatch clock_;
  double last_ = -1.0;
  int last_pct_ = 0;
};

}  // namespace

int cmdRun(int argc, char** argv) {
  std::string scene_path, out_dir;
  std::vector<std::string> overrides;
  bool no_render = false, slices = false, quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) -> std::string {
      if (i + 1 >= argc) throw Error(std::string(flag) + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      runUsage(stdout);
      return 0;
    } else if (a == "--out") {
      out_dir = value("--out");
    } else if (a == "--set") {
      overrides.push_back(value("--set"));
    } else if (a.rfind("--set=", 0) == 0) {
      overrides.push_back(a.substr(6));
    } else if (a == "--no-render") {
      no_render = true;
    } else if (a == "--slices") {
      slices = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      throw Error("unknown option '" + a + "' (see terracut run --help)");
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      throw Error("unexpected argument '" + a + "'");
    }
  }
  if (scene_path.empty() || out_dir.empty()) {
    runUsage(stderr);
    return 2;
  }

  const Scene scene = loadScene(scene_path, overrides);
  const bool render = scene.render.enabled && !no_render;
  OutputDir out(out_dir);
  out.writeJson("scene.resolved.json", resolvedJson(scene), 2);

  SimulationOptions opt;
  opt.log_slices = slices;
  opt.need_mesh = render;
  opt.keep_records = false;  // streamed to forces.json below
  if (!quiet) std::fprintf(stderr, "terracut: %s, %d steps of %g s\n", scene.name.c_str(), scene.stepCount(), scene.dt);
  Simulation sim(scene, opt);
  std::unique_ptr<FrameWriter> frames;
  if (render) frames = std::make_unique<FrameWriter>(scene, out.staging() / "frames");

  // forces.json step by step; the meta block's step count is the run's (an interrupted run
  // leaves only the staging folder, which is discarded).
  StepLogWriter forces(out.staging() / "forces.json", sim.forcesMeta(sim.stepCount()));
  Progress progress(sim.stepCount(), quiet);
  std::vector<double> frame_ms;  // wall time per rendered frame [ms]
  if (frames) {
    Stopwatch sw;
    frames->write(sim);
    frame_ms.push_back(sw.ms());
  }
  while (!sim.done()) {
    sim.step();
    {
      Stopwatch sw;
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

  forces.finish();
  out.writeJson("timings.json", sim.timingsJson(), -1);
  nlohmann::json summary = sim.summaryJson();
  summary["frames"] = frames ? frames->count() : 0;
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
  if (!quiet) {
    std::fprintf(stderr, "terracut: wrote %s/{forces,summary,timings,scene.resolved}.json", out_dir.c_str());
    if (frames) std::fprintf(stderr, " and %d frames in %s/frames/", frames->count(), out_dir.c_str());
    std::fprintf(stderr, "\n");
  }
  return 0;
}

}  // namespace terracut::app
