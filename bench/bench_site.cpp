// Site construction benchmark: the 100 m x 100 m site, 20 m of soil below a gently rolling
// surface (sum of sines, about +-1 m of relief), at dx = 0.05 m (2001 x 2001 x 451 vertices,
// about 3.6 M blocks). Prints one JSON line: fill time, dense block count, grid memory and
// the process's peak resident set (VmHWM). Not a test: it reports figures.
//
//   bench_site [--dx 0.05] [--threads 2] [--terrain sine|dome|plane|obj:PATH]
//
// buildSite() is the reusable part (a carving benchmark can start from the same site).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>

#include "core/stopwatch.h"
#include "core/error.h"
#include "levelset/sparse_grid.h"
#include "levelset/terrain.h"
#include "levelset/volume.h"

using namespace terracut;

namespace {

struct SiteOptions {
  double dx = 0.05;             ///< grid spacing [m]
  double size = 100.0;          ///< site edge in x and y [m]
  double depth = 20.0;          ///< soil depth below z = 0 [m]
  double headroom = 2.5;        ///< air above z = 0 [m]
  std::string terrain = "sine"; ///< sine | dome | plane | obj:PATH (an OBJ terrain sheet)
  int threads = 2;
};

/// Gentle relief: three plane waves, slopes below 0.3, heights within +-1 m.
std::vector<SineWave> siteRelief() {
  const double two_pi = 2.0 * M_PI;
  return {{0.6, two_pi / 40.0 * Vec2(0.96, 0.28), 0.4},
          {0.3, two_pi / 17.0 * Vec2(-0.5, 0.866), 1.3},
          {0.1, two_pi / 7.0 * Vec2(0.2, -0.98), 2.1}};
}

std::unique_ptr<Terrain> siteTerrain(const SiteOptions& o) {
  if (o.terrain == "sine") return makeSineTerrain(0.0, siteRelief());
  if (o.terrain == "dome") return makeDomeTerrain(0.0, Vec2(0.5 * o.size, 0.5 * o.size), 10.0, 2.0);
  if (o.terrain == "plane") return makePlaneTerrain(0.0);
  if (o.terrain.size() > 4 && o.terrain.compare(0, 4, "obj:") == 0) return makeMeshTerrain(o.terrain.substr(4));
  throw Error("bench_site: unknown terrain '" + o.terrain + "'");
}

struct Site {
  std::unique_ptr<SparseGrid> grid;
  std::unique_ptr<Terrain> terrain;
  double fill_seconds = 0.0;  ///< wall time of fillGrid [s]
};

Site buildSite(const SiteOptions& o) {
  Site s;
  s.terrain = siteTerrain(o);
  s.grid = std::make_unique<SparseGrid>(Vec3(0, 0, -o.depth), Vec3(o.size, o.size, o.headroom), o.dx);
  const Stopwatch fill_watch;
  fillGrid(*s.grid, *s.terrain, o.threads);
  s.fill_seconds = fill_watch.seconds();
  return s;
}

long statusKb(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(key);
  while (std::getline(f, line))
    if (line.compare(0, n, key) == 0) return std::stol(line.substr(n + 1));
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    SiteOptions o;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (i + 1 >= argc) throw Error("bench_site: " + a + " needs a value");
      if (a == "--dx") o.dx = std::stod(argv[++i]);
      else if (a == "--threads") o.threads = std::stoi(argv[++i]);
      else if (a == "--terrain") o.terrain = argv[++i];
      else throw Error("bench_site: unknown option " + a);
    }
    const Site s = buildSite(o);
    const SparseGrid& g = *s.grid;
    const Stopwatch vol_watch;
    const double vol = totalVolume(g, VolumeEstimator::Centered);
    const double vol_s = vol_watch.seconds();
    const Vec3i d = g.dims(), b = g.blockDims();
    std::printf(
        "{\"bench\":\"site\",\"terrain\":\"%s\",\"dx\":%g,\"threads\":%d,\"dims\":[%d,%d,%d],"
        "\"blocks\":%ld,\"dense_blocks\":%zu,\"fill_s\":%.3f,\"volume_s\":%.3f,"
        "\"soil_volume_m3\":%.1f,\"grid_memory_mb\":%.1f,\"peak_rss_mb\":%.1f}\n",
        o.terrain.c_str(), o.dx, o.threads, d.x(), d.y(), d.z(), long(b.x()) * b.y() * b.z(),
        g.denseBlockCount(), s.fill_seconds, vol_s, vol, g.memoryBytes() / 1048576.0,
        statusKb("VmHWM:") / 1024.0);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
