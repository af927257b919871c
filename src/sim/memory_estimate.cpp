#include "sim/memory_estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <unistd.h>

#include "core/error.h"
#include "levelset/sparse_grid.h"
#include "levelset/obj_loader.h"
#include "levelset/terrain.h"

namespace terracut {

double MemoryEstimate::total() const {
  double t = 0.0;
  for (const MemoryTerm& m : terms) t += m.bytes;
  return t;
}

std::string MemoryEstimate::table() const {
  std::vector<MemoryTerm> sorted = terms;
  std::sort(sorted.begin(), sorted.end(), [](const MemoryTerm& a, const MemoryTerm& b) { return a.bytes > b.bytes; });
  std::string out;
  for (const MemoryTerm& m : sorted) out += "  " + m.what + " (" + m.keys + "): " + formatBytes(m.bytes) + "\n";
  return out;
}

namespace {
std::string fileName(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}
}  // namespace

MemoryEstimate estimateMemory(const Scene& s, bool log_slices, bool render) {
  MemoryEstimate e;
  constexpr double B = SparseGrid::kBlock;
  double bd[3];
  for (int a = 0; a < 3; ++a) {
    const double n = SparseGrid::vertexCount(s.grid.max[a] - s.grid.min[a], s.grid.dx);
    bd[a] = std::ceil(n / B);
  }
  const double blocks = bd[0] * bd[1] * bd[2];
  // Per block: slot index and version (4 + 4 B) and the fill's state byte. Dense blocks: a
  // terrain surface crosses each block column about once and spans two blocks vertically
  // (the band is +-dx), twice that for the tool's carved surface and meshing headroom.
  const double dense = std::min(blocks, 4.0 * bd[0] * bd[1]);
  const double block_bytes = B * B * B * sizeof(float);
  // Plus the change log's fixed storage (SparseGrid::kChangeLogCapacity block ids).
  const double log_bytes = double(SparseGrid::kChangeLogCapacity) * sizeof(int32_t);
  e.terms.push_back({"grid", "grid.dx, grid.min, grid.max", blocks * 9.0 + dense * block_bytes * 1.5 + log_bytes});
  // Terrain and tool assets: their own sizes, read from the files' headers or counted in one
  // pass, not the grid's, set their memory. Peak resident memory measured with
  // /usr/bin/time on flat_cut (0.02 s), against the plane terrain's 59 MB:
  // - a heightmap: 36.6 B per pixel for PNGs of 6000 x 6000 and 20000 x 20000 black pixels
  //   (1.37 and 14.6 GB; the second a 389 kB file): the decoded grey levels (8 B, freed
  //   after loading), the heights (8 B), the slope maxima per cell (16 B) and their pyramid
  //   (16 / 3 B);
  // - an OBJ mesh: 384 B per triangle (a terrain sheet of 490,000 vertices and 976,000
  //   triangles, 35 MB: 453 MB) and 39 B per vertex (the same vertices under 2 triangles:
  //   78 MB): the triangles, the signed distance's pseudonormals and tree, and the validity
  //   check's edge tables.
  constexpr double kHeightmapBytesPerPixel = 40.0, kMeshBytesPerTriangle = 400.0, kMeshBytesPerVertex = 40.0;
  if (s.terrain.type == TerrainType::Heightmap) {
    const double pixels = heightmapHeaderPixels(s.terrain.path);
    if (pixels > 0.0) {
      e.terms.push_back({"terrain heightmap " + fileName(s.terrain.path), "terrain.path",
                         pixels * kHeightmapBytesPerPixel});
    }
  }
  auto mesh = [&](const std::string& what, const std::string& key, const std::string& path) {
    const ObjCounts c = countObj(path);
    if (c.readable) {
      e.terms.push_back({what + " " + fileName(path), key,
                         c.triangles * kMeshBytesPerTriangle + c.vertices * kMeshBytesPerVertex});
    }
  };
  if (s.terrain.type == TerrainType::Mesh) mesh("terrain mesh", "terrain.path", s.terrain.path);
  if (const MeshShape* m = s.tool.shape.mesh()) mesh("tool mesh", "tool.shape.path", m->path);
  if (s.particles.enabled) {
    // The Bullet body and, measured, far more that grows as the radius shrinks (particleBytes).
    e.terms.push_back({"particles", "particles.max_count, particles.radius",
                       double(s.particles.max_count) * particleBytes(s.particles.radius)});
  }
  // forces.json is streamed to disk step by step (sim/step_log.h); what stays in memory per
  // step is its timings (PhaseTimings: a double per phase; kTimingBytesPerStep).
  const double steps = std::ceil(s.duration / s.dt);
  (void)log_slices;  // slice records are streamed with their step
  e.terms.push_back({"step timings", "dt, duration", steps * kTimingBytesPerStep});
  if (render) {
    // RGBA8 readback, 4x multisampled colour and depth renderbuffers, PNG encoding.
    e.terms.push_back({"frames", "render.width, render.height",
                       double(s.render.width) * s.render.height * (4.0 + 4.0 * 8.0 + 4.0)});
  }
  return e;
}

double particleBytes(double radius) {
  return radius > 0.0 ? std::clamp(kParticleByteMetres / radius, kMinParticleBytes, kMaxParticleBytes)
                      : kMaxParticleBytes;
}

double physicalMemoryBytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES);
  const long page = ::sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? double(pages) * double(page) : 0.0;
}

double defaultMemoryBudget() {
  const double phys = physicalMemoryBytes();
  return phys > 0.0 ? 0.5 * phys : 8.0 * 1024.0 * 1024.0 * 1024.0;
}

std::string formatBytes(double bytes) {
  // Powers of 1024, as parseBytes reads its units: "--max-memory 200M" is printed back as
  // "200 MiB", not as the 210 MB its bytes make in powers of 1000.
  static constexpr const char* kUnits[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB"};
  size_t u = 0;
  double v = bytes;
  // The next unit from 1000 on, so that 3 digits never need an exponent (1023 B: "0.999 KiB").
  while (u + 1 < std::size(kUnits) && std::abs(v) >= 1000.0) {
    v /= 1024.0;
    ++u;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g %s", v, kUnits[u]);
  return buf;
}

double parseBytes(const std::string& text, const std::string& flag) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !std::isfinite(v) || v <= 0.0)
    throw Error(flag + ": expected a positive size such as 2G, 512M or 1000000, got '" + text + "'");
  std::string unit(end);
  double scale = 1.0;
  if (unit.empty() || unit == "B") {
    scale = 1.0;
  } else if (unit == "k" || unit == "K" || unit == "kB" || unit == "KB" || unit == "KiB") {
    scale = 1024.0;
  } else if (unit == "M" || unit == "MB" || unit == "MiB") {
    scale = 1024.0 * 1024.0;
  } else if (unit == "G" || unit == "GB" || unit == "GiB") {
    scale = 1024.0 * 1024.0 * 1024.0;
  } else if (unit == "T" || unit == "TB" || unit == "TiB") {
    scale = 1024.0 * 1024.0 * 1024.0 * 1024.0;
  } else {
    throw Error(flag + ": unknown unit '" + unit + "' in '" + text + "' (" + kByteUnits + ")");
  }
  return v * scale;
}

}  // namespace terracut
