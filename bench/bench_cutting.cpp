// Cutting model benchmark (prints JSON lines):
//  (a) time per step of overlap + slicing + slope estimation + FEE (CuttingModel::evaluate)
//      for a 5 m blade, 60 deg rake, 0.5 m deep, flat ground, dx = 0.05 m, w_s = 0.1 m, with
//      the default window (cutting.slope_window = "wedge") and the fixed window with the
//      march cutting.slope_march = 3 m and 1 m;
//  (b) convergence: total force error against width x the 2D FEE of the exact wedge, for
//      dx = 0.2, 0.1, 0.05, 0.025 m and w_s = 0.1, 0.2 m (wedge window), with the time per step.
// Each case carves 10 steps at 0.01 m/step (1 m/s, dt = 0.01 s) to a steady state, then times
// `steps` further steps (carve not timed). The machine is shared: the step time is the thread
// CPU time (clock_gettime(CLOCK_THREAD_CPUTIME_ID)), which other processes do not inflate; the
// phase figures are CuttingResult's wall-clock ms_* (means). Usage:
//   bench_cutting [steps=40] [repeat=1]   (repeat > 1: only (a) with the default window, run
//                                          `repeat` times, for profiling)
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "core/stopwatch.h"
#include "../tests/cutting/cutting_scenario.h"

using namespace terracut;
using namespace terracut::test;

namespace {
/// CPU time of the calling thread [ms].
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * double(ts.tv_sec) + 1e-6 * double(ts.tv_nsec);
}

struct Figures {
  double median_ms = 0, max_ms = 0, wall_median_ms = 0, overlap_ms = 0, slope_ms = 0, fee_ms = 0;
  double force_error = 0, depth = 0, rho_deg = 0, force = 0, reference = 0;
  int slices = 0;
  long cells = 0;
};

/// march <= 0: the wedge window; otherwise the fixed window with that march [m].
Figures run(double dx, double slice_width, double march, int steps) {
  const double width = 5.0, rake = deg(60), depth = 0.5, length = 2.5;
  // Surface and tip off the vertex lattice (0.013 m), so no resolution is exact by alignment.
  auto terrain = makePlaneTerrain(0.013);
  PlateCut cut(*terrain, Vec3(-2.0, -2.7, -1.0), Vec3(0.5 + std::max(march, 2.0) + 0.3, 2.7, 0.6), dx, width, length, 0.05);
  cut.place(platePose(rake, Vec3(0, 0, 0.013 - depth)));
  cut.move(Vec3(0.1, 0, 0), 10);
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slice_width = slice_width;
  if (march > 0.0) {
    cfg.slope_window = SlopeWindowMode::Fixed;
    cfg.slope_march = march;
  }
  CuttingModel model(soil, cfg, *cut.tool);
  std::vector<double> ms, wall;
  Figures f;
  CuttingResult r;
  for (int s = 0; s < steps; ++s) {
    cut.move(Vec3(0.01, 0, 0), 1);
    const CuttingStepInput input = cut.input(Vec3(1, 0, 0));
    const Stopwatch watch;
    const double c0 = threadCpuMs();
    r = model.evaluate(*cut.grid, cut.last, input);
    ms.push_back(threadCpuMs() - c0);
    wall.push_back(watch.ms());
    f.overlap_ms += r.ms_overlap / steps;
    f.slope_ms += r.ms_slope / steps;
    f.fee_ms += r.ms_fee / steps;
  }
  f.median_ms = median(ms);
  f.max_ms = *std::max_element(ms.begin(), ms.end());
  f.wall_median_ms = median(wall);
  const WedgeInput in{0.0, rake, depth, 0.0};
  const FeeResult ref = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1.0);
  const Vec2 ref2 = width * toolForcePerWidth(ref, in);
  const Vec3 ref3(ref2.x(), 0.0, ref2.y());
  f.force = r.force.norm();
  f.reference = ref3.norm();
  f.force_error = (r.force - ref3).norm() / ref3.norm();
  f.depth = r.depth_mean;
  f.rho_deg = r.rho_mean * 180.0 / std::acos(-1.0);
  f.slices = r.slices_active;
  f.cells = r.cells_evaluated;
  return f;
}

void print(const char* bench, double dx, double ws, double march, const Figures& f) {
  std::printf("{\"bench\": \"%s\", \"dx\": %g, \"slice_width\": %g, \"slope_window\": \"%s\", \"slope_march\": %g, \"slices_active\": %d, "
              "\"cells\": %ld, \"cpu_ms_per_step_median\": %.4f, \"cpu_ms_per_step_max\": %.4f, "
              "\"wall_ms_per_step_median\": %.4f, \"ms_overlap\": %.4f, "
              "\"ms_slope\": %.4f, \"ms_fee\": %.4f, \"force\": %.2f, \"force_reference\": %.2f, "
              "\"force_rel_error\": %.5f, \"depth_mean\": %.5f, \"rho_mean_deg\": %.4f}\n",
              bench, dx, ws, march > 0.0 ? "fixed" : "wedge", std::max(march, 0.0), f.slices, f.cells, f.median_ms, f.max_ms, f.wall_median_ms, f.overlap_ms, f.slope_ms, f.fee_ms,
              f.force, f.reference, f.force_error, f.depth, f.rho_deg);
  std::fflush(stdout);
}
}  // namespace

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::max(1, std::atoi(argv[1])) : 40;
  const int repeat = argc > 2 ? std::max(1, std::atoi(argv[2])) : 1;
  if (repeat > 1) {
    for (int q = 0; q < repeat; ++q) print("step_time_5m_blade", 0.05, 0.1, 0.0, run(0.05, 0.1, 0.0, steps));
    return 0;
  }
  for (double march : {0.0, 3.0, 1.0}) print("step_time_5m_blade", 0.05, 0.1, march, run(0.05, 0.1, march, steps));
  for (double ws : {0.1, 0.2}) {
    for (double dx : {0.2, 0.1, 0.05, 0.025}) print("convergence", dx, ws, 0.0, run(dx, ws, 0.0, std::max(1, steps / 4)));
  }
  return 0;
}
