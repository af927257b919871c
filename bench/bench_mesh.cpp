// Marching-cubes throughput and incremental re-mesh cost (docs/model.md section 7).
//
// Grid: flat ground (soil below z = 0) in the example scene's box, 10 m x 8 m x 3 m at
// dx = 0.05 (201 x 161 x 61 vertices). Figures, one JSON line each:
//   - full: fullRebuild() time and throughput in grid cells per second (all cells, the
//     uniform ones included, since skipping them cheaply is part of the method) and in
//     classified cells per second (cells of non-uniform chunks);
//   - incremental: update() after a typical blade step: a plate 5 m wide moving 1 cm per step
//     through the ground raises the values of a 5 m x 0.1 m x 0.6 m slab of vertices to
//     max(f, -f_tool), as carving does; median / max over the steps. Target: <= 1 ms.
// Both chunk sizes C = 8 and 16 are measured; ChunkedMesher::kDefaultChunkCells follows them.
// Usage: bench_mesh [steps]   (default 200)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

#include "core/stopwatch.h"
#include "levelset/sparse_grid.h"
#include "mesh/chunked_mesher.h"

using namespace terracut;

namespace {

// CPU time of this thread [ms]: on a shared machine, wall time also counts other processes.
double cpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Soil below z = 0: uniform blocks away from the band, dense blocks across it.
void fillFlat(SparseGrid& g) {
  const double dx = g.dx();
  const int B = SparseGrid::kBlock;
  for (int bk = 0; bk < g.blockDims().z(); ++bk) {
    const double z0 = g.position(0, 0, bk * B).z(), z1 = g.position(0, 0, bk * B + B - 1).z();
    for (int bj = 0; bj < g.blockDims().y(); ++bj)
      for (int bi = 0; bi < g.blockDims().x(); ++bi) {
        if (z1 < -dx) {
          g.setBlockUniform(bi, bj, bk, SparseGrid::BlockState::Soil);
        } else if (z0 <= dx) {
          for (int k = bk * B; k < std::min(bk * B + B, g.dims().z()); ++k)
            for (int j = bj * B; j < std::min(bj * B + B, g.dims().y()); ++j)
              for (int i = bi * B; i < std::min(bi * B + B, g.dims().x()); ++i) g.set(i, j, k, float(g.position(i, j, k).z()));
        }
      }
  }
}

// Signed distance to an axis-aligned box [m].
double boxSdf(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  const Vec3 q = (p - 0.5 * (lo + hi)).cwiseAbs() - 0.5 * (hi - lo);
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

struct Sequence {
  std::vector<double> wall_ms, cpu_ms, carve_ms;  ///< per step
  std::vector<double> rebuilt, changed;
  double values_changed = 0.0;  ///< per step
  size_t triangles = 0;
};

// The blade: a plate 5 m wide (y), 5 cm thick (x), from z = -0.5 up out of the ground, moving
// +x by 1 cm per step. Each step raises the values of the slab of vertices within dx of its
// front face (5 m x 0.1 m x 0.6 m) to max(f, -f_tool), then updates the mesher.
Sequence bladeSequence(SparseGrid& grid, ChunkedMesher& mesher, int steps) {
  const double dx = grid.dx();
  Sequence out;
  long changed_values = 0;
  for (int s = 0; s < steps; ++s) {
    const double front = 0.5 + 0.01 * s;  // [m]
    const Vec3 lo(front - 0.05, -2.5, -0.5), hi(front, 2.5, 0.5);
    Stopwatch watch;
    const auto idx = [&](double x, int a) { return int(std::floor((x - grid.origin()[a]) / dx)); };
    for (int k = idx(-0.5 - dx, 2); k <= idx(0.1, 2); ++k)
      for (int j = idx(-2.5 - dx, 1); j <= idx(2.5 + dx, 1) + 1; ++j)
        for (int i = idx(front - dx, 0); i <= idx(front + dx, 0); ++i) {
          const float old = grid.get(i, j, k);
          const float nv = std::max(old, float(-boxSdf(grid.position(i, j, k), lo, hi)));
          if (nv != old) {
            grid.set(i, j, k, nv);
            ++changed_values;
          }
        }
    out.carve_ms.push_back(watch.ms());
    watch.restart();
    const double c1 = cpuMs();
    mesher.update(grid);
    const double c2 = cpuMs();
    out.wall_ms.push_back(watch.ms());
    out.cpu_ms.push_back(c2 - c1);
    out.rebuilt.push_back(mesher.lastStats().chunks_rebuilt);
    out.changed.push_back(mesher.lastStats().chunks_changed);
  }
  out.values_changed = double(changed_values) / steps;
  out.triangles = mesher.triangleCount();
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::max(1, std::atoi(argv[1])) : 200;
  const int reps = 3;  // the blade sequence is replayed; per step the fastest replay counts
  const double dx = 0.05;
  for (const int C : {8, 16}) {
    SparseGrid ground(Vec3(-2, -4, -2), Vec3(8, 4, 1), dx);
    fillFlat(ground);
    const Vec3i d = ground.dims();
    const double cells = double(d.x() - 1) * (d.y() - 1) * (d.z() - 1);

    ChunkedMesher mesher(C);
    std::vector<double> full_ms, full_cpu;
    for (int rep = 0; rep < 5; ++rep) {
      const Stopwatch watch;
      const double c0 = cpuMs();
      mesher.fullRebuild(ground);
      full_cpu.push_back(cpuMs() - c0);
      full_ms.push_back(watch.ms());
    }
    const double tf = *std::min_element(full_cpu.begin(), full_cpu.end());
    const MeshUpdateStats fs = mesher.lastStats();
    std::printf(
        "{\"bench\": \"mesh_full\", \"chunk_cells\": %d, \"dx\": %.3f, \"grid_cells\": %.0f, \"cpu_ms_min\": %.3f, "
        "\"wall_ms_median\": %.3f, \"cells_per_s\": %.4g, \"classified_cells_per_s\": %.4g, \"chunks\": %d, "
        "\"chunks_uniform\": %d, \"triangles\": %zu, \"vertices\": %zu}\n",
        C, dx, cells, tf, median(full_ms), cells / (tf * 1e-3), double(fs.cells_visited) / (tf * 1e-3),
        fs.chunks_rebuilt, fs.chunks_uniform, mesher.triangleCount(), mesher.vertexCount());

    std::vector<Sequence> runs;
    for (int rep = 0; rep < reps; ++rep) {
      SparseGrid grid = ground;
      ChunkedMesher inc(C);
      inc.update(grid);
      runs.push_back(bladeSequence(grid, inc, steps));
    }
    std::vector<double> best_cpu(steps), best_wall(steps);
    for (int s = 0; s < steps; ++s) {
      best_cpu[s] = best_wall[s] = 1e300;
      for (const Sequence& r : runs) {
        best_cpu[s] = std::min(best_cpu[s], r.cpu_ms[s]);
        best_wall[s] = std::min(best_wall[s], r.wall_ms[s]);
      }
    }
    const Sequence& r0 = runs.front();
    double mean = 0.0;
    for (const double v : best_cpu) mean += v / steps;
    std::printf(
        "{\"bench\": \"mesh_incremental\", \"chunk_cells\": %d, \"steps\": %d, \"replays\": %d, "
        "\"update_cpu_ms_median\": %.4f, \"update_cpu_ms_mean\": %.4f, \"update_cpu_ms_max\": %.4f, "
        "\"update_wall_ms_median\": %.4f, \"update_wall_ms_max\": %.4f, \"carve_ms_median\": %.4f, "
        "\"chunks_rebuilt_median\": %.0f, \"chunks_changed_median\": %.0f, \"values_changed_per_step\": %.1f, "
        "\"target_ms\": 1.0, \"triangles\": %zu}\n",
        C, steps, reps, median(best_cpu), mean, *std::max_element(best_cpu.begin(), best_cpu.end()),
        median(best_wall), *std::max_element(best_wall.begin(), best_wall.end()), median(r0.carve_ms),
        median(r0.rebuilt), median(r0.changed), r0.values_changed, r0.triangles);
  }
  return 0;
}
