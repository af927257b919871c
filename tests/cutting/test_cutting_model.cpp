#include <doctest/doctest.h>

#include <cstdio>

#include "cutting/cutting_model.h"
#include "cutting/cutting_scenario.h"

using namespace terracut;
using namespace terracut::test;

TEST_CASE("probe") {
  const double dx = 0.05, rake = deg(60), depth = 0.5;
  auto terrain = makePlaneTerrain(0.0);
  PlateCut cut(*terrain, Vec3(-2.0, -0.7, -1.0), Vec3(2.0, 0.7, 0.4), dx, 1.0, (depth + 0.4) / std::sin(rake), 0.05);
  cut.place(platePose(rake, Vec3(0, 0, -depth)));
  cut.move(Vec3(0.1, 0, 0), 10);
  int nz = 0, nb = 0;
  for (auto& q : cut.last.removed) {
    Vec3 l = cut.pose.toLocal(q.tool_point);
    Vec3 o = cut.pose.dirToLocal(q.position - q.tool_point); if (std::abs(l.x()) < 0.01) std::printf("P x %.3f y %.4f z %.4f  off %.4f %.4f %.4f dV %.2e\n", l.x(), l.y(), l.z(), o.x(), o.y(), o.z(), q.volume);
    if (l.z() < -1e-6) ++nb; else ++nz;
  }
  std::printf("front %d back/bottom %d\n", nz, nb);
  SoilParams soil;
  CuttingConfig cfg;
  cfg.slope_march = 1.5;
  CuttingModel model(soil, cfg, *cut.tool);
  CuttingResult r = model.evaluate(*cut.grid, cut.last, cut.input(Vec3(1, 0, 0)));
  std::printf("removed %zu valid %d n %g %g %g active %d force %g %g %g\n", cut.last.removed.size(), r.plane.valid,
              r.plane_normal.x(), r.plane_normal.y(), r.plane_normal.z(), r.slices_active, r.force.x(), r.force.y(), r.force.z());
  for (auto& s : r.slices)
    std::printf("k %d w %.3f act %d a %.4f rho %.4f d %.4f len %.4f samp %d F %.1f beta %.3f\n", s.index, s.width, s.active,
                s.alpha * 180 / M_PI, s.rho * 180 / M_PI, s.depth, s.submerged_length, s.samples, s.force.x(), s.beta);
  WedgeInput in{0.0, rake, depth, 0.0};
  FeeResult f = solveFeeWithVelocity(soil, in, Vec2(1, 0), -1);
  Vec2 fw = toolForcePerWidth(f, in);
  std::printf("ref F %g fx/width %g fz %g ms %g %g %g\n", f.force_per_width, fw.x(), fw.y(), r.ms_overlap, r.ms_slope, r.ms_fee);
}
