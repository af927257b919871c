// Milliseconds per frame of the offline renderer for a scene the size of the default
// experiment (docs/model.md section 11): a 10 m x 8 m soil surface at dx = 0.05 m (64,000 triangles
// in 16 x 16-cell chunks, as the chunked mesher keeps them), a 5 m x 2.5 m plate, 500
// particles and 50 slope lines, at 1280 x 720 with 4x MSAA. Target: <= 150 ms a frame.
//
//   bench_render [--frames N] [--width W] [--height H] [--out frame.png]
//   (experiments: BENCH_SAMPLES=0 for no MSAA, BENCH_SHADER_DIR=DIR for other shaders)
//
// Prints one JSON object: the cached case (chunks uploaded once, as in a run where most
// chunks do not change) and the worst case (every chunk re-uploaded every frame), each as
// median and minimum wall ms and median process CPU ms (all llvmpipe threads) over N frames
// after one warm-up frame; plus the frame without particles and an empty frame, and the
// 1-minute load average, since wall time on a shared machine means little without it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "core/stopwatch.h"
#include "render/frame_scene.h"
#include "render/image.h"
#include "render/renderer.h"

using namespace terracut;
using Eigen::Vector3f;

namespace {

float height(float x, float y) {
  // A dome (docs/model.md section 10 "dome") and a trench the blade has cut.
  const float r2 = (x - 5.0f) * (x - 5.0f) + (y - 1.0f) * (y - 1.0f);
  const float dome = r2 < 4.0f ? 0.8f * (1.0f - r2 / 4.0f) : 0.0f;
  const float in = std::abs(y) < 2.5f ? 1.0f : std::max(0.0f, 1.0f - (std::abs(y) - 2.5f) / 0.3f);
  const float trench = x < 1.0f ? -0.5f * in * std::min(1.0f, (1.0f - x) / 0.4f) : 0.0f;
  return dome + trench;
}

/// One chunk of the heightfield: cells [i0, i1) x [j0, j1) of spacing dx from (x0, y0).
TriangleMesh chunk(float x0, float y0, float dx, int i0, int i1, int j0, int j1) {
  TriangleMesh m;
  const int nx = i1 - i0;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const float x = x0 + i * dx, y = y0 + j * dx, e = 0.5f * dx;
      m.positions.emplace_back(x, y, height(x, y));
      const float hx = (height(x + e, y) - height(x - e, y)) / (2 * e);
      const float hy = (height(x, y + e) - height(x, y - e)) / (2 * e);
      m.normals.push_back(Vector3f(-hx, -hy, 1.0f).normalized());
    }
  auto id = [&](int i, int j) { return static_cast<uint32_t>((j - j0) * (nx + 1) + (i - i0)); };
  for (int j = j0; j < j1; ++j)
    for (int i = i0; i < i1; ++i)
      m.indices.insert(m.indices.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j),
                                         id(i + 1, j + 1), id(i, j + 1)});
  return m;
}

TriangleMesh box(const Vector3f& lo, const Vector3f& hi) {
  TriangleMesh m;
  for (int c = 0; c < 8; ++c)
    m.positions.emplace_back((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                             (c & 4) ? hi.z() : lo.z());
  m.indices = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4,
               2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
  return m;
}

double cpuMs() {  // process CPU time (all llvmpipe threads) [ms]
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

/// Median wall and CPU ms per frame of `frames` renders of `scene` (after one warm-up).
struct Timing {
  double wall_median, wall_min, cpu_median;
};

template <class Before>
Timing timeFrames(Renderer& r, FrameScene& scene, int frames, Before before, Image* last) {
  r.render(scene);
  std::vector<double> wall, cpu;
  for (int f = 0; f < frames; ++f) {
    before(scene, f);
    const Stopwatch watch;
    const double c0 = cpuMs();
    Image img = r.render(scene);
    wall.push_back(watch.ms());
    cpu.push_back(cpuMs() - c0);
    if (last) *last = std::move(img);
  }
  return {median(wall), *std::min_element(wall.begin(), wall.end()), median(cpu)};
}

std::string json(const Timing& t) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "{\"wall_median\": %.1f, \"wall_min\": %.1f, \"cpu_median\": %.1f}",
                t.wall_median, t.wall_min, t.cpu_median);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 10, width = 1280, height_px = 720;
  std::string out;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--frames")) frames = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--width")) width = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--height")) height_px = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--out")) out = argv[i + 1];
    else {
      std::fprintf(stderr, "usage: bench_render [--frames N] [--width W] [--height H] [--out F]\n");
      return 2;
    }
  }

  // Soil: grid.min/max of the default scene's footprint, 10 m x 8 m at dx = 0.05 m.
  const float x0 = -2.0f, y0 = -4.0f, dx = 0.05f;
  const int nx = 200, ny = 160, c = 16;
  std::vector<TriangleMesh> chunks;
  for (int j = 0; j < ny; j += c)
    for (int i = 0; i < nx; i += c)
      chunks.push_back(chunk(x0, y0, dx, i, std::min(nx, i + c), j, std::min(ny, j + c)));

  // The blade of the default scene: 5 m wide, 2.5 m long, 5 cm thick, at 60 deg.
  const TriangleMesh plate = box(Vector3f(-2.5f, 0.0f, -0.05f), Vector3f(2.5f, 2.5f, 0.0f));
  Eigen::Matrix4f blade = Eigen::Matrix4f::Identity();
  const Vector3f bz = Vector3f(0.866f, 0.0f, 0.5f).normalized(), bx(0, 1, 0);
  blade.block<3, 1>(0, 0) = bx;
  blade.block<3, 1>(0, 1) = bz.cross(bx);
  blade.block<3, 1>(0, 2) = bz;
  blade.block<3, 1>(0, 3) = Vector3f(1.0f, 0.0f, -0.5f);

  FrameScene scene;  // default camera of the scene schema: eye (-6,-8,5), target (2,0,0)
  for (size_t k = 0; k < chunks.size(); ++k)
    scene.meshes.push_back({&chunks[k], kSoilColour, Eigen::Matrix4f::Identity(), DrawKind::Soil,
                            k + 1, 0});
  scene.meshes.push_back({&plate, kToolColour, blade, DrawKind::Tool, 0, 0});
  uint64_t s = 42;
  auto rnd = [&s] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<float>((s >> 40) & 0xFFFFFF) / 16777216.0f;
  };
  for (int i = 0; i < 500; ++i)
    scene.spheres.push_back({Vector3f(1.1f + 0.8f * rnd(), -2.4f + 4.8f * rnd(), 0.05f + 0.3f * rnd()),
                             0.05f, kParticleColour});
  for (int i = 0; i < 50; ++i) {
    const float y = -2.45f + 0.1f * i;
    scene.lines.push_back({Vector3f(1.0f, y, -0.1f), Vector3f(2.2f, y, 0.0f), kLineColour});
  }

  Stopwatch watch;
  RendererOptions ropt;
  if (const char* d = std::getenv("BENCH_SHADER_DIR")) ropt.shader_dir = d;  // experiments
  if (const char* n = std::getenv("BENCH_SAMPLES")) ropt.samples = std::atoi(n);
  Renderer renderer(width, height_px, ropt);
  const double init_ms = watch.ms();
  watch.restart();
  renderer.render(scene);  // first frame: uploads every chunk
  const double first_ms = watch.ms();
  const long triangles = renderer.lastStats().triangles;
  auto nothing = [](FrameScene&, int) {};

  Image img;
  const Timing cached = timeFrames(renderer, scene, frames, nothing, &img);
  const Timing uploaded = timeFrames(
      renderer, scene, frames,
      [](FrameScene& sc, int f) { for (auto& m : sc.meshes) m.version = 1000 + f; }, nullptr);
  // Where the time goes: the same frame without particles, and an empty frame (sky,
  // MSAA resolve and readback only).
  FrameScene no_spheres = scene;
  no_spheres.spheres.clear();
  const Timing soil_tool_lines = timeFrames(renderer, no_spheres, frames, nothing, nullptr);
  FrameScene empty;
  const Timing empty_frame = timeFrames(renderer, empty, frames, nothing, nullptr);
  if (!out.empty()) writePng(out, img);

  const char* lp = std::getenv("LP_NUM_THREADS");
  double load = -1.0;
  if (std::FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &load) != 1) load = -1.0;
    std::fclose(f);
  }
  std::printf(
      "{\"bench\": \"render\", \"width\": %d, \"height\": %d, \"gl\": \"%s\", "
      "\"LP_NUM_THREADS\": \"%s\", \"loadavg_1min\": %.2f, \"chunks\": %zu, \"triangles\": %ld, "
      "\"spheres\": %zu, \"lines\": %zu, \"frames\": %d, \"context_ms\": %.1f, "
      "\"first_frame_ms\": %.1f, \"cached_ms\": %s, \"all_chunks_uploaded_ms\": %s, "
      "\"no_particles_ms\": %s, \"empty_frame_ms\": %s, \"target_ms\": 150, "
      "\"meets_target\": %s}\n",
      width, height_px, renderer.glInfo().c_str(), lp ? lp : "default", load, chunks.size(),
      triangles, scene.spheres.size(), scene.lines.size(), frames, init_ms, first_ms,
      json(cached).c_str(), json(uploaded).c_str(), json(soil_tool_lines).c_str(),
      json(empty_frame).c_str(), cached.wall_median <= 150.0 ? "true" : "false");
  return 0;
}
