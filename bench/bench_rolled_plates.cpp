// Rolled and turned plates on flat ground against the 2D FEE (docs/model.md, "A sweep of
// rolled plates"). Each case is a plate at a random rake (40-80 deg), width (0.3-1.5 m), edge
// depth (0.1-0.45 m), roll about the direction of travel (-25..25 deg), in 30 % of the cases
// also turned within its own plane (yaw -30..30 deg), its edge centre off the vertex columns
// by -0.1..0.1 m, cut 10 steps of 0.02 m along +x, on ground rising at ALPHA (deg, negative:
// falling) along +x through the origin (0: flat). In every slicing plane y = const the wedge is
// the 2D one (alpha = ALPHA, rho = rake + ALPHA) at the depth d(y), perpendicular to the slope
// line, of the plate's lowest point there (the test "a plate turned within its own plane ..."
// in tests/cutting/test_cutting_model.cpp says why), so the model's normal force is compared
// with
//   - the integral of the 2D FEE's normal force over the wetted width (d(y) from the front face
//     at the step's pose sampled 0.4 mm across its width into 1 mm bins of y; midpoint rule), and
//   - the midpoint rule on the model's own slices: sum of w_s N(d(centre)), which isolates the
//     slices' depths and widths from the discretisation of a slanted side by slices of w_s,
// and each slice's depth with d at its centre (in cells). Prints JSON lines (as the other
// benches, tools/run_benchmarks.sh): per case the range of the ratios over the 10 steps, the
// spread (max - min) of the first and the largest depth error; then the worst of each.
// Nothing is asserted. Usage: bench_rolled_plates [SEED [CASES [DX [ALPHA]]]] (defaults 2 25 0.1 0)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "cutting/cutting_model.h"
#include "cutting/fee.h"
#include "../tests/cutting/cutting_scenario.h"

using namespace terracut;
using namespace terracut::test;

int main(int argc, char** argv) {
  const unsigned seed = argc > 1 ? unsigned(std::atoi(argv[1])) : 2u;
  const int cases = argc > 2 ? std::atoi(argv[2]) : 25;
  const double dx = argc > 3 ? std::atof(argv[3]) : 0.1;     // [m]
  const double alpha = argc > 4 ? std::atof(argv[4]) : 0.0;  // [deg]
  if (cases <= 0 || !(dx > 0.0) || !(std::abs(alpha) < 45.0)) {
    std::fprintf(stderr, "usage: bench_rolled_plates [SEED [CASES [DX [ALPHA]]]] (|ALPHA| < 45 deg)\n");
    return 2;
  }
  const double ca = std::cos(deg(alpha)), sa = std::sin(deg(alpha));
  const InclinedPlane ground(deg(alpha), 0.0);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const SoilParams soil;
  double worst_spread = 0.0, worst_midpoint = 0.0, worst_depth = 0.0;
  for (int run = 0; run < cases; ++run) {
    const double rake = 40 + 40 * uniform(rng), width = 0.3 + 1.2 * uniform(rng);  // [deg], [m]
    const double depth = 0.1 + 0.35 * uniform(rng), roll = -25 + 50 * uniform(rng);  // [m], [deg]
    const double yaw = uniform(rng) < 0.3 ? -30 + 60 * uniform(rng) : 0.0;            // [deg]
    const double y0 = -0.1 + 0.2 * uniform(rng);                                      // [m]
    const Vec3 w_in(std::sin(deg(yaw)), std::cos(deg(yaw)) * std::cos(deg(roll)), std::cos(deg(yaw)) * std::sin(deg(roll)));
    const Vec3 n(std::sin(deg(rake)), 0.0, std::cos(deg(rake)));
    auto normalPerWidth = [&](double d) {  // [N/m]
      if (d <= 1e-9) return 0.0;
      return solveFeeWithVelocity(soil, WedgeInput{deg(alpha), deg(rake + alpha), d, 0.0}, Vec2(1, 0), -1.0)
          .normal_per_width;
    };
    const Vec3 x = (w_in - w_in.dot(n) * n).normalized(), y = n.cross(x);
    const Vec3 tip(0, y0, -depth);
    const double length = 1.2;  // [m]
    // per 1 mm bin of y in [-2, 2): the least n_g . p of the front face (minus the depth of its
    // lowest point below the slope line), n_g = (-sin alpha, 0, cos alpha)
    std::vector<double> lowest(4000);
    double expected = 0.0;  // [N]
    auto hand = [&](const Vec3& tip_now) {
      std::fill(lowest.begin(), lowest.end(), 1e9);
      const int across = int(std::ceil(width / 4e-4));
      for (int i = 0; i <= across; ++i) {
        for (int j = 0; j <= 800; ++j) {
          const Vec3 p = tip_now + width * (-0.5 + double(i) / across) * x + length * (j / 800.0) * y;
          const int bin = int(std::floor((p.y() + 2.0) * 1000.0));
          if (bin >= 0 && bin < 4000) lowest[size_t(bin)] = std::min(lowest[size_t(bin)], -sa * p.x() + ca * p.z());
        }
      }
      expected = 0.0;
      for (double z : lowest) {
        if (z < 0.0) expected += 1e-3 * normalPerWidth(-z);
      }
    };
    auto depthAt = [&](double yq) {
      return std::max(0.0, -lowest[size_t(std::clamp(int(std::floor((yq + 2.0) * 1000.0)), 0, 3999))]);
    };
    Pose pose;
    pose.position = tip;
    pose.rotation = toolFrame(n, w_in);
    PlateCut cut(ground, Vec3(-1.5, -1.5, -1.2), Vec3(4.0, 1.5, 0.8), dx, width, length, 0.05);
    cut.place(pose);
    CuttingModel model(soil, CuttingConfig{}, *cut.tool);
    double int_lo = 1e9, int_hi = -1e9, mid_lo = 1e9, mid_hi = -1e9, depth_err = 0.0;
    for (int step = 1; step <= 10; ++step) {
      cut.move(Vec3(0.02, 0, 0), 1);
      const CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
      hand(cut.pose.position);  // on sloping ground the depth changes from step to step
      double midpoint = 0.0;  // [N]
      for (const SliceRecord& sl : r.slices) {
        midpoint += sl.width * normalPerWidth(depthAt(sl.centre.y()));
        depth_err = std::max(depth_err, std::abs(sl.depth - depthAt(sl.centre.y())) / dx);
      }
      int_lo = std::min(int_lo, r.normal / expected), int_hi = std::max(int_hi, r.normal / expected);
      mid_lo = std::min(mid_lo, r.normal / midpoint), mid_hi = std::max(mid_hi, r.normal / midpoint);
    }
    worst_spread = std::max(worst_spread, int_hi - int_lo);
    worst_midpoint = std::max({worst_midpoint, std::abs(mid_lo - 1.0), std::abs(mid_hi - 1.0)});
    worst_depth = std::max(worst_depth, depth_err);
    std::printf("{\"case\": %d, \"seed\": %u, \"dx\": %g, \"alpha_deg\": %g, \"rake_deg\": %.2f, \"width\": %.4f, "
                "\"depth\": %.4f, \"roll_deg\": %.2f, \"yaw_deg\": %.2f, \"y0\": %.4f, \"integral_ratio_min\": %.5f, "
                "\"integral_ratio_max\": %.5f, \"integral_ratio_spread\": %.5f, \"midpoint_ratio_min\": %.5f, "
                "\"midpoint_ratio_max\": %.5f, \"depth_error_cells\": %.3f}\n",
                run, seed, dx, alpha, rake, width, depth, roll, yaw, y0, int_lo, int_hi, int_hi - int_lo, mid_lo, mid_hi,
                depth_err);
  }
  std::printf("{\"case\": \"worst\", \"seed\": %u, \"cases\": %d, \"dx\": %g, \"alpha_deg\": %g, "
              "\"integral_ratio_spread\": %.5f, \"midpoint_ratio_deviation\": %.5f, \"depth_error_cells\": %.3f}\n",
              seed, cases, dx, alpha, worst_spread, worst_midpoint, worst_depth);
  return 0;
}
