// Carving benchmark (docs/model.md section 2, steps 2-3). Prints JSON lines:
//  (a) "trench": a 5 m x 2.5 m x 0.05 m plate at 60 deg (normal (0.866, 0, 0.5), width axis
//      (0, 1, 0)), edge 0.5 m below flat ground, cutting 2 m along +x at 1 m/s with 60 steps
//      per second, for dx in {0.2, 0.1, 0.05, 0.025} and both volume estimators: removed volume
//      against the analytic swept volume, and the carving time per step;
//  (b) "target": the same cut at dx = 0.05 (centred estimator, re-distancing on): median and
//      max time per step and the vertices visited / changed per step, with and without
//      CarveOptions::start_carved (the step loop sets it: the start pose is not re-carved);
//  (c) "lanes": the target cut carved side by side into two grids, step by step alternating
//      which goes first, one with CarveOptions::lanes on two threads (core/lanes.h) and one
//      without: the median time per step of each, the median of the per-step ratios, and
//      whether the two grids' removed volumes agree bit for bit. Needs two idle cores.
// Single thread except (c); times are wall clock of carve() alone.
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "core/lanes.h"
#include "core/stopwatch.h"
#include "../tests/levelset/carve_helpers.h"
#include "levelset/carve.h"

using namespace terracut;

namespace {

double cpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * double(ts.tv_sec) + 1e-6 * double(ts.tv_nsec);
}

struct Run {
  double removed = 0.0, expected = 0.0;
  std::vector<double> ms;   ///< wall clock per step [ms]
  std::vector<double> cpu;  ///< thread CPU time per step [ms] (robust when the machine is shared)
  std::vector<long> visited, changed;
  int substeps = 0;
  size_t dense_blocks = 0;
};

// The cut of cases (a)-(c): a 5 m x 2.5 m x 0.05 m plate at 60 deg, its edge 0.5 m below flat
// ground z = 0, moving 2 m along +x at 1 m/s in steps of 1/60 s.
struct TrenchCut {
  static constexpr double kWidth = 5.0, kLength = 2.5, kThickness = 0.05;  // [m]
  static constexpr double kDepth = 0.5, kTravel = 2.0, kSpeed = 1.0, kDt = 1.0 / 60.0;  // [m], [m], [m/s], [s]
  const Vec3 normal = Vec3(0.866, 0.0, 0.5).normalized();
  const int steps = int(std::lround(kTravel / (kSpeed * kDt)));
  static SparseGrid grid(double dx) {
    SparseGrid g(Vec3(-1.6, -2.8, -1.0), Vec3(2.6, 2.8, 0.6), dx);
    testing::fillFlat(g, 0.0);
    return g;
  }
  static std::unique_ptr<ToolShape> plate() { return makePlateTool(kWidth, kLength, kThickness); }
  /// The plate's pose at the end of step s (s = -1: the start).
  Pose pose(int s) const {
    Pose p;
    p.rotation = toolFrame(normal, Vec3::UnitY());
    p.position = Vec3(kTravel * (s + 1) / steps, 0.0, -kDepth);
    return p;
  }
};

Run trench(double dx, VolumeEstimator e, bool start_carved = true) {
  const TrenchCut cut;
  SparseGrid grid = TrenchCut::grid(dx);
  auto plate = TrenchCut::plate();
  CarveOptions opt;
  opt.estimator = e;
  Run r;
  for (int s = 0; s < cut.steps; ++s) {
    opt.start_carved = start_carved && s > 0;  // as the step loop does: the previous step ended at pose(s - 1)
    const double c0 = cpuMs();
    const Stopwatch watch;
    const CarveResult c = carve(grid, *plate, cut.pose(s - 1), cut.pose(s), opt);
    const double wall_ms = watch.ms();
    r.cpu.push_back(cpuMs() - c0);
    r.ms.push_back(wall_ms);
    r.visited.push_back(c.vertices_visited);
    r.changed.push_back(c.vertices_changed);
    r.removed += c.removed_volume;
    r.substeps = c.substeps;
  }
  r.dense_blocks = grid.denseBlockCount();
  const Vec2 n2(cut.normal.x(), cut.normal.z());
  r.expected = TrenchCut::kWidth * testing::area(testing::sweptSection(0.0, -TrenchCut::kDepth, n2, TrenchCut::kLength,
                                                                       TrenchCut::kThickness, TrenchCut::kTravel, 0.0));
  return r;
}

// Case (c): the target cut into two grids in lock-step, one carved in two lanes.
void lanesSideBySide() {
  const TrenchCut cut;
  SparseGrid one = TrenchCut::grid(0.05), two = TrenchCut::grid(0.05);
  auto plate = TrenchCut::plate();
  Lanes lanes(2);
  std::vector<double> ms_one, ms_two, ratio;
  double removed_one = 0.0, removed_two = 0.0;
  for (int s = 0; s < cut.steps; ++s) {
    const Pose pose = cut.pose(s - 1), next = cut.pose(s);
    CarveOptions opt;
    opt.start_carved = s > 0;
    double t_one = 0.0, t_two = 0.0;
    for (int q = 0; q < 2; ++q) {
      const bool split = (q == 0) == (s % 2 == 0);  // alternate which grid goes first
      opt.lanes = split ? &lanes : nullptr;
      if (split) {
        // In the step loop the helper is awake when the carve starts (it polls for 250 us
        // after each job, and the step wakes it early); here the other grid's carve ran in
        // between, so wake it first, untimed.
        lanes.prepare();
        const Stopwatch wait;
        while (wait.ms() < 0.2) {
        }
      }
      const Stopwatch watch;
      const CarveResult c = carve(split ? two : one, *plate, pose, next, opt);
      (split ? t_two : t_one) = watch.ms();
      (split ? removed_two : removed_one) += c.removed_volume;
    }
    ms_one.push_back(t_one);
    ms_two.push_back(t_two);
    ratio.push_back(t_two / t_one);
  }
  std::printf(
      "{\"case\": \"lanes\", \"dx\": 0.05, \"steps\": %d, \"median_ms_one_lane\": %.4f, \"median_ms_two_lanes\": %.4f, "
      "\"median_ratio_two_over_one\": %.3f, \"removed_identical\": %s}\n",
      cut.steps, median(ms_one), median(ms_two), median(ratio), removed_one == removed_two ? "true" : "false");
}

template <class T>
double mean(const std::vector<T>& v) {
  double s = 0.0;
  for (T x : v) s += double(x);
  return v.empty() ? 0.0 : s / double(v.size());
}

}  // namespace

int main(int argc, char** argv) {
  // "--target" runs only case (b) (for profiling).
  const bool only_target = argc > 1 && std::string(argv[1]) == "--target";
  for (double dx : {0.2, 0.1, 0.05, 0.025}) {
    if (only_target) break;
    for (VolumeEstimator e : {VolumeEstimator::Centered, VolumeEstimator::Paper}) {
      const Run r = trench(dx, e);
      std::printf(
          "{\"case\": \"trench\", \"dx\": %g, \"estimator\": \"%s\", \"removed_m3\": %.6f, \"analytic_m3\": %.6f, "
          "\"rel_error\": %.5f, \"median_ms_per_step\": %.4f, \"median_cpu_ms_per_step\": %.4f, \"max_ms_per_step\": %.4f, "
          "\"substeps\": %d}\n",
          dx, e == VolumeEstimator::Centered ? "centered" : "paper", r.removed, r.expected,
          r.removed / r.expected - 1.0, median(r.ms), median(r.cpu), *std::max_element(r.ms.begin(), r.ms.end()), r.substeps);
      std::fflush(stdout);
    }
  }
  for (bool start_carved : {true, false}) {
  const Run t = trench(0.05, VolumeEstimator::Centered, start_carved);
  std::printf(
      "{\"case\": \"target\", \"start_carved\": %s, \"dx\": 0.05, \"steps\": %zu, \"median_ms_per_step\": %.4f, \"median_cpu_ms_per_step\": %.4f, "
      "\"max_ms_per_step\": %.4f, \"max_cpu_ms_per_step\": %.4f, "
      "\"target_ms\": 0.3, \"visited_per_step\": %.0f, \"changed_per_step\": %.0f, \"substeps\": %d, "
      "\"dense_blocks\": %zu}\n",
      start_carved ? "true" : "false", t.ms.size(), median(t.ms), median(t.cpu), *std::max_element(t.ms.begin(), t.ms.end()),
      *std::max_element(t.cpu.begin(), t.cpu.end()), mean(t.visited), mean(t.changed),
      t.substeps, t.dense_blocks);
  }
  lanesSideBySide();
  return 0;
}
