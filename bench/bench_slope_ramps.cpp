// Slope-break criterion of the wedge window beyond the blade it was stated for
// (docs/slope_estimation.md section 7, "Other blades and cells"). The criterion (the test
// "flat ground, then a 10/20/30 deg ramp 1.5 m ahead ..." in tests/cutting/test_slope_window.cpp,
// which checks it for a 60 deg rake, 0.25 m deep, dx = 0.05 m): in every step in which every
// active slice's wedge front lies at least 0.2 m short of the break, alpha within 0.5 deg of 0,
// rho within 0.5 deg of the rake and d within dx/4 of the depth (the flat values); once every
// wedge stands on the ramp (its tool end past the break by a cell, d > 0.1 m), alpha within
// 1.5 deg of the ramp's angle. Here the same plate (1 m wide, default soil and cutting keys)
// runs at rakes of 20-110 deg, depths 0.15 and 0.3 m, cells of 0.04, 0.05 and 0.07 m and breaks
// 1.0, 1.5 and 2.0 m ahead, into ramps of 10, 20 and 30 deg up and down, 4 cm per step, until
// six steps stood on the ramp (at most 90 steps). Nothing is asserted: it prints one line per
// case (its worst deviations, "FAIL" where the criterion is broken) and a count per rake and
// cell size. Usage: bench_slope_ramps [--all] (--all: every case's line, not only failures)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <utility>

#include "../tests/cutting/cutting_scenario.h"

using namespace terracut;
using namespace terracut::test;

namespace {
struct Outcome {
  int flat_steps = 0, ramp_steps = 0, bad = 0;
  double alpha = 0, rho = 0, depth = 0, ramp_alpha = 0;  // worst deviations [rad, rad, m, rad]
};

Outcome runCase(double dx, double rake, double depth, double x_break, double ramp, double up) {
  constexpr double kStep = 0.04;  // [m] per step
  Ramp terrain(x_break, ramp, up);
  PlateCut cut = rampCut(terrain, up, x_break, dx, rake, depth);
  SoilParams soil;
  CuttingConfig cfg;
  CuttingModel model(soil, cfg, *cut.tool);
  Outcome o;
  for (int n = 0; n < 90 && o.ramp_steps < 6; ++n) {
    cut.move(Vec3(kStep, 0, 0), 1);
    const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
    if (r.slices_active == 0) break;  // down the ramp the blade leaves the soil
    const BreakPhase phase = breakPhase(r, x_break, dx);
    const bool all_flat = phase.flat, all_ramp = phase.ramp;
    for (const SliceRecord& s : r.slices) {
      if (!s.active) continue;
      if (all_flat) {
        o.alpha = std::max(o.alpha, std::abs(s.alpha));
        o.rho = std::max(o.rho, std::abs(s.rho - rake));
        o.depth = std::max(o.depth, std::abs(s.depth - depth));
        o.bad += std::abs(s.alpha) >= deg(0.5) || std::abs(s.rho - rake) >= deg(0.5) ||
                 std::abs(s.depth - depth) >= dx / 4;
      } else if (all_ramp) {
        o.ramp_alpha = std::max(o.ramp_alpha, std::abs(s.alpha - up * ramp));
        o.bad += std::abs(s.alpha - up * ramp) >= deg(1.5);
      }
    }
    o.flat_steps += all_flat;
    o.ramp_steps += all_ramp;
  }
  return o;
}
}  // namespace

int main(int argc, char** argv) {
  const bool all = argc > 1 && std::strcmp(argv[1], "--all") == 0;
  if (argc > 2 || (argc == 2 && !all)) {
    std::fprintf(stderr, "usage: bench_slope_ramps [--all]\n");
    return 2;
  }
  constexpr double kToDeg = 180.0 / 3.14159265358979323846;
  std::map<std::pair<int, int>, std::pair<int, int>> summary;  // (rake deg, dx mm) -> (failing, cases)
  int failing = 0, cases = 0;
  for (double rake_deg : {20.0, 30.0, 45.0, 60.0, 75.0, 90.0, 110.0})
    for (double dx : {0.04, 0.05, 0.07})
      for (double depth : {0.15, 0.3})
        for (double x_break : {1.0, 1.5, 2.0})
          for (double ramp_deg : {10.0, 20.0, 30.0})
            for (double up : {1.0, -1.0}) {
              const Outcome o = runCase(dx, deg(rake_deg), depth, x_break, deg(ramp_deg), up);
              const bool fail = o.bad > 0;
              ++cases;
              failing += fail;
              auto& row = summary[{int(rake_deg), int(std::lround(dx * 1000))}];
              row.first += fail;
              ++row.second;
              if (fail || all) {
                std::printf("rake %3.0f deg  dx %.2f m  d %.2f m  break %.1f m  ramp %+3.0f deg: %2d flat, %d ramp steps, "
                            "%3d slice-steps off | worst: alpha %.2f deg, rho %.2f deg, d %.4f m (dx/4 %.4f), "
                            "ramp alpha %.2f deg%s\n",
                            rake_deg, dx, depth, x_break, up * ramp_deg, o.flat_steps, o.ramp_steps, o.bad,
                            o.alpha * kToDeg, o.rho * kToDeg, o.depth, dx / 4, o.ramp_alpha * kToDeg,
                            fail ? "  FAIL" : "");
              }
            }
  std::printf("\nfailing cases per rake and cell size (of %d each):\n", cases / int(summary.size()));
  std::printf("rake [deg] | dx 0.04 | dx 0.05 | dx 0.07\n");
  for (double rake_deg : {20.0, 30.0, 45.0, 60.0, 75.0, 90.0, 110.0}) {
    std::printf("%10.0f", rake_deg);
    for (int mm : {40, 50, 70}) std::printf(" | %7d", summary[{int(rake_deg), mm}].first);
    std::printf("\n");
  }
  std::printf("%d of %d cases fail\n", failing, cases);
  return 0;
}
