// Test and benchmark helper: a plate carved through a terrain for a few steps, then the
// cutting model evaluated on the last step (tests/cutting/*, bench/bench_cutting.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

#include "cutting/cutting_model.h"
#include "levelset/carve.h"
#include "levelset/sparse_grid.h"
#include "levelset/terrain.h"
#include "levelset/tool_shape.h"

namespace terracut::test {

inline double deg(double d) { return d * std::numbers::pi / 180.0; }

/// Soil below the plane through (0, 0, height) rising at `slope` [rad] along +x (an inclined
/// plane; exact signed distance).
class InclinedPlane : public Terrain {
 public:
  InclinedPlane(double slope, double height) : n_(-std::sin(slope), 0.0, std::cos(slope)), h_(height) {}
  double sdf(const Vec3& p) const override { return n_.dot(p - Vec3(0, 0, h_)); }

 private:
  Vec3 n_;
  double h_;
};

/// Soil in the block x > x0, z < top (a vertical face at x0 looking towards -x).
class Cliff : public Terrain {
 public:
  Cliff(double x0, double top) : x0_(x0), top_(top) {}
  double sdf(const Vec3& p) const override {
    const double a = x0_ - p.x(), b = p.z() - top_;  // both < 0 inside
    if (a <= 0.0 && b <= 0.0) return std::max(a, b);
    return std::hypot(std::max(a, 0.0), std::max(b, 0.0));
  }

 private:
  double x0_, top_;
};

/// Flat ground z = 0 for x < x_break, then a ramp at `angle` [rad] rising (up = +1) or
/// falling (up = -1) along +x. Union (up) or intersection (down) of two half-spaces: the zero
/// set is exact, the distance near the crease a bound (the grid clamps it to +-dx anyway).
class Ramp : public Terrain {
 public:
  Ramp(double x_break, double angle, double up) : x0_(x_break), n_(-up * std::sin(angle), 0.0, std::cos(angle)), up_(up) {}
  double sdf(const Vec3& p) const override {
    const double flat = p.z(), ramp = n_.dot(p - Vec3(x0_, 0, 0));
    return up_ > 0.0 ? std::min(flat, ramp) : std::max(flat, ramp);
  }

 private:
  double x0_;
  Vec3 n_;
  double up_;
};

/// Pose of a plate whose face leans back at `rake` [rad] from the horizontal and looks along
/// `heading` (+1: +x, -1: -x), with its cutting-edge centre at `tip`.
inline Pose platePose(double rake, const Vec3& tip, double heading = 1.0) {
  const Vec3 normal(heading * std::sin(rake), 0.0, std::cos(rake));
  Pose p;
  p.position = tip;
  p.rotation = toolFrame(normal, Vec3(0, heading, 0));
  return p;
}

/// A grid holding `terrain`, a plate tool, and a carve history.
struct PlateCut {
  std::unique_ptr<SparseGrid> grid;
  std::unique_ptr<ToolShape> tool;
  Pose pose;
  CarveResult last;
  CarveOptions options;

  PlateCut(const Terrain& terrain, const Vec3& lo, const Vec3& hi, double dx, double width,
           double length, double thickness)
      : grid(std::make_unique<SparseGrid>(lo, hi, dx)),
        tool(makePlateTool(width, length, thickness)) {
    fillGrid(*grid, terrain);
  }

  /// Place the tool (carving what it occupies) without treating it as a step.
  void place(const Pose& p) {
    pose = p;
    last = carve(*grid, *tool, p, p, options);
  }
  /// Move by `displacement` and `rotation` (about the tool origin) over `steps` equal steps.
  void move(const Vec3& displacement, int steps, const Quat& turn = Quat::Identity()) {
    for (int s = 0; s < steps; ++s) {
      Pose next = pose;
      next.position += displacement / steps;
      next.rotation = Quat::Identity().slerp(1.0 / steps, turn) * pose.rotation;
      next.rotation.normalize();
      last = carve(*grid, *tool, pose, next, options);
      pose = next;
    }
  }
  CuttingStepInput input(const Vec3& velocity, const Vec3& omega = Vec3::Zero()) const {
    CuttingStepInput in;
    in.pose = pose;
    in.velocity = velocity;
    in.angular_velocity = omega;
    return in;
  }
};

/// The slope-break scene (the window tests, bench_slope_ramps): a 1 m wide, 1.4 m long plate
/// at `rake` [rad], its tip `depth` [m] below the flat ground of `terrain` (a Ramp at x_break
/// rising or falling with `up`), in a grid from x = -1 m to x_break + 2.6 m.
inline PlateCut rampCut(const Ramp& terrain, double up, double x_break, double dx, double rake, double depth) {
  const double zlo = up > 0 ? -0.7 : -1.8, zhi = up > 0 ? 1.9 : 0.5;
  PlateCut cut(terrain, Vec3(-1.0, -0.7, zlo), Vec3(x_break + 2.6, 0.7, zhi), dx, 1.0, 1.4, 0.05);
  cut.place(platePose(rake, Vec3(0, 0, -depth)));
  return cut;
}

/// Where a step of the slope-break scene stands: `flat` when every active slice's wedge lies
/// at least 0.2 m short of the break: its front, and its tip too (a blade of low rake leads
/// its wedge with its tip: at 20 deg and 0.3 m deep the tip came within 0.1 m of the break
/// with the front 0.2 m short of it, and the ground above it no longer at the cut's depth);
/// `ramp` when every wedge stands on the ramp (its tool end a cell past the break, d > 0.1 m).
struct BreakPhase {
  bool flat = true, ramp = true;
};
inline BreakPhase breakPhase(const CuttingResult& r, double x_break, double dx) {
  BreakPhase b;
  for (const SliceRecord& s : r.slices) {
    if (!s.active) continue;
    b.flat = b.flat && std::max({s.line_a.x(), s.line_b.x(), s.tip.x()}) <= x_break - 0.2;
    b.ramp = b.ramp && s.line_a.x() > x_break + dx && s.depth > 0.1;
  }
  return b;
}

}  // namespace terracut::test
