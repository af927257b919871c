// The fuzz harnesses (libFuzzer targets in fuzz/fuzz_*.cpp), header-only so that the normal
// test build replays the regression corpus through the very same code
// (tests/app/test_fuzz_regressions.cpp). Each harness feeds bytes to one loader and accepts
// exactly one outcome besides success: a terracut::Error (a message naming the problem).
// Anything else -- another exception type, a crash, a leak, a sanitizer report, a hang -- is
// a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "core/error.h"
#include "levelset/mesh_validity.h"
#include "levelset/obj_loader.h"
#include "levelset/terrain.h"
#include "render/image.h"
#include "scene/scene.h"

namespace terracut::fuzz {

inline std::string text(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

/// Scene text -> validated scene (the loader, the schema, the cross-key checks).
inline int sceneLoader(const uint8_t* data, size_t size) {
  try {
    const Scene s = loadSceneText(text(data, size), "fuzz.json", "/nonexistent-fuzz-dir");
    (void)resolvedJson(s);
  } catch (const Error&) {
  }
  return 0;
}

/// --set overrides (one per line) applied to a small valid scene.
inline int setParser(const uint8_t* data, size_t size) {
  static const nlohmann::json base = nlohmann::json::parse(R"({
    "dt": 0.02, "duration": 0.2,
    "grid": {"dx": 0.1, "min": [-1, -1, -1], "max": [3.5, 1, 0.6]},
    "tool": {"motion": {"type": "joints", "joints": [{"pivot": [0, 0, 1], "rates": [{"t": 0, "rate_deg_s": 10}]}]}}
  })");
  std::vector<std::string> overrides;
  std::stringstream ss(text(data, size));
  std::string line;
  while (std::getline(ss, line) && overrides.size() < 16) overrides.push_back(line);
  try {
    (void)loadSceneJson(base, "/nonexistent-fuzz-dir", overrides);
  } catch (const Error&) {
  }
  return 0;
}

/// The bytes in a per-process file in /dev/shm (or /tmp), for loaders that read a file;
/// removed when the returned guard goes.
class ScratchFile {
 public:
  ScratchFile(const uint8_t* data, size_t size, const char* extension) {
    static const std::filesystem::path dir = std::filesystem::exists("/dev/shm") ? "/dev/shm" : "/tmp";
    path_ = (dir / ("terracut_fuzz_" + std::to_string(::getpid()) + extension)).string();
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  }
  ~ScratchFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);  // leave nothing behind in /dev/shm
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// OBJ text -> mesh -> topology and the terrain/tool validity checks; and the memory
/// estimate's count of the same file, which must never be below what the loader read.
inline int objLoader(const uint8_t* data, size_t size) {
  std::istringstream in(text(data, size));
  const ScratchFile file(data, size, ".obj");
  const ObjCounts counts = countObj(file.path());
  try {
    const ObjMesh m = parseObj(in, "fuzz.obj");
    if (!counts.readable || counts.vertices < double(m.vertices.size()) || counts.triangles < double(m.triangles.size()))
      __builtin_trap();  // the estimate would undercount this mesh
    const MeshTopology t = analyseMesh(m.vertices, m.triangles);
    Aabb grid;
    grid.extend(Vec3(-1, -1, -1));
    grid.extend(Vec3(1, 1, 1));
    try {
      checkToolMesh(t, "fuzz.obj");
    } catch (const Error&) {
    }
    checkTerrainMesh(t, "fuzz.obj", &grid);
  } catch (const Error&) {
  }
  return 0;
}

/// Image bytes (PGM P2/P5, or anything stb_image reads) -> heightmap terrain; an image the
/// loader takes must have a size in the memory estimate's reading of its header. The same
/// bytes go to readPng (terracut compare, the render reference checks).
inline int pgmLoader(const uint8_t* data, size_t size) {
  const ScratchFile file(data, size, ".pgm");
  try {
    const Image img = readPng(file.path());
    if (img.rgb.size() != size_t(img.width) * size_t(img.height) * 3) __builtin_trap();
  } catch (const Error&) {
  }
  const double claimed = heightmapHeaderPixels(file.path());
  try {
    const auto t = makeHeightmapTerrain(file.path(), Vec2(10, 10), 0.0, 1.0);
    if (!(claimed >= 4.0)) __builtin_trap();  // loaded (at least 2 x 2 pixels) but not estimated
    (void)t->sdf(Vec3(5, 5, 0.5));
    // The grid fill's band-limited column (its slope square, or the pyramid's blocks).
    const double z[3] = {-0.5, 0.5, 1.5};
    double f[3];
    t->sdfColumnBand(5, 5, z, 3, 0.05, f);
    t->sdfColumnBand(0.01, 9.99, z, 3, 2.0, f);
  } catch (const Error&) {
  }
  return 0;
}

}  // namespace terracut::fuzz
