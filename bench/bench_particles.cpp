// Time per particle step against particle count (docs/model.md section 6; target: 2000 particles
// <= 10 ms a step). Particles rest in three layers on a flat terrain mesh (ChunkedMesher of a
// dx = 0.05 m grid) and a 5 m blade pushes into them at 0.5 m/s. Measured per step: the
// Bullet step with contact gathering and the rest/merge scan (ParticleSystem::step), the
// terrain sync, and the surcharge over 25 slices of 0.2 m. Prints one JSON object.
//
//   bench_particles [steps [count]]   (default 100 timed steps after 100 settling steps;
//                                     count: run only that particle count, e.g. for profiling)
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "core/stopwatch.h"
#include "levelset/sparse_grid.h"
#include "levelset/tool_shape.h"
#include "mesh/chunked_mesher.h"
#include "particles/particle_system.h"

using namespace terracut;

namespace {

// Process CPU time: the machine is shared, and the particle step is single-threaded, so CPU
// time is the step's cost without the other processes' load.
double nowMs() { return 1000.0 * double(std::clock()) / CLOCKS_PER_SEC; }

struct Figures {
  int count = 0;
  double mean_ms = 0, median_ms = 0, max_ms = 0, surcharge_ms = 0, sync_ms = 0;
  double tool_force_x = 0, q_mean = 0;
  size_t triangles = 0, collision_triangles = 0;
};

Figures run(int n, int steps) {
  const double dx = 0.05, h = 0.013, dt = 0.01;
  SparseGrid grid(Vec3(-1, -3, -0.5), Vec3(9, 3, 1.5), dx);
  const Vec3i d = grid.dims();
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i)
        grid.set(i, j, k, float(std::clamp(grid.position(i, j, k).z() - h, -dx, dx)));
  ChunkedMesher mesher;
  mesher.update(grid);
  ParticleConfig cfg;
  cfg.enabled = true;
  cfg.max_count = n;
  cfg.rest_time = 1e9;  // keep the count fixed
  if (const char* e = std::getenv("BENCH_ROLLING")) cfg.rolling_friction = std::atof(e);
  if (const char* e = std::getenv("BENCH_ITER")) cfg.solver_iterations = std::atoi(e);
  ParticleSystem ps(cfg, Vec3(0, 0, -9.81), grid, VolumeEstimator::Centered);
  double t0 = nowMs();
  ps.syncTerrain(mesher);
  const double sync_full = nowMs() - t0;
  (void)sync_full;

  // Three layers, 22 across (4.6 m), as deep as n needs, starting 0.1 m ahead of the blade.
  const double r = cfg.radius, s = 2 * r + 0.01;
  const int across = 22, per_layer_row = across;
  for (int m = 0; m < n; ++m) {
    const int layer = m % 3, q = m / 3;
    const int j = q % per_layer_row, i = q / per_layer_row;
    const double off = layer == 1 ? 0.5 * s : 0.0;
    ps.addParticle(Vec3(0.2 + r + i * s + off, -2.3 + r + j * s + off, h + r + 0.002 + layer * 1.5 * r + 0.02 * layer));
  }

  auto blade = makePlateTool(5.0, 1.0, 0.05);
  ToolState ts;
  ts.pose.rotation = toolFrame(Vec3(1, 0, 0), Vec3(0, 1, 0));
  ts.velocity = Vec3(0.5, 0, 0);
  std::vector<SliceRecord> slices;
  for (int k = -12; k <= 12; ++k) {
    SliceRecord sr;
    sr.index = k;
    sr.active = true;
    sr.line_a = Vec3(0.0, (k + 0.5) * 0.2, h);
    sr.line_b = Vec3(1.0, (k + 0.5) * 0.2, h);
    slices.push_back(sr);
  }
  Figures f;
  f.count = ps.count();
  f.triangles = mesher.triangleCount();
  f.collision_triangles = ps.terrainCollisionTriangles();
  std::vector<double> times;
  double sur = 0, syn = 0;
  for (int step = 0; step < 100 + steps; ++step) {
    const double t = (step + 1) * dt;
    // The blade stands still while the layers settle, then advances.
    const double x = step < 100 ? 0.0 : 0.5 * (t - 1.0);
    ts.velocity = step < 100 ? Vec3::Zero() : Vec3(0.5, 0, 0);
    ts.pose.position = Vec3(x, 0.0, h - 0.05);
    ps.setTool(*blade, ts);
    t0 = nowMs();
    ps.step(dt, grid);
    const double t1 = nowMs();
    mesher.update(grid);
    ps.syncTerrain(mesher);
    const double t2 = nowMs();
    const auto qs = ps.surcharge(slices, 0.2);
    const double t3 = nowMs();
    if (step >= 100) {
      times.push_back(t1 - t0);
      syn += t2 - t1;
      sur += t3 - t2;
      f.tool_force_x += ps.toolForce().x() / steps;
      double qm = 0;
      for (const auto& [k, v] : qs) qm += v / qs.size();
      f.q_mean += qm / steps;
    }
  }
  for (double v : times) f.mean_ms += v / times.size();
  f.median_ms = median(times);
  f.max_ms = *std::max_element(times.begin(), times.end());
  f.surcharge_ms = sur / steps;
  f.sync_ms = syn / steps;
  f.count = ps.count();
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::max(1, std::atoi(argv[1])) : 100;
  std::printf("{\n  \"bench\": \"particles\",\n  \"timed_steps\": %d,\n  \"dt\": 0.01,\n  \"results\": [\n", steps);
  std::vector<int> counts = {250, 500, 1000, 2000};
  if (argc > 2) counts = {std::max(1, std::atoi(argv[2]))};
  const int nc = int(counts.size());
  for (int c = 0; c < nc; ++c) {
    const Figures f = run(counts[c], steps);
    std::printf("    {\"particles\": %d, \"terrain_triangles\": %zu, \"collision_triangles\": %zu, \"step_ms_mean\": %.3f, \"step_ms_median\": %.3f, "
                "\"step_ms_max\": %.3f, \"sync_ms_mean\": %.4f, \"surcharge_ms_mean\": %.4f, "
                "\"tool_force_x_mean_N\": %.2f, \"Q_mean_N_per_m\": %.2f}%s\n",
                f.count, f.triangles, f.collision_triangles, f.mean_ms, f.median_ms, f.max_ms, f.sync_ms, f.surcharge_ms, f.tool_force_x,
                f.q_mean, c < nc - 1 ? "," : "");
    std::fflush(stdout);
  }
  std::printf("  ]\n}\n");
  return 0;
}
