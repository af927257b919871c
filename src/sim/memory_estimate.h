// Memory a run will need, estimated from the scene before anything is allocated, so that a
// scene too large for the machine is refused at once with the keys responsible, instead of
// dying in std::bad_alloc after minutes (docs/hostile_input.md, "Resource limits").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scene/scene.h"

namespace terracut {

struct MemoryTerm {
  std::string what;    ///< "grid", "particles", "step log", "frames"
  std::string keys;    ///< the scene keys that set it ("grid.dx, grid.min, grid.max")
  double bytes = 0.0;  ///< estimate [B]
};

struct MemoryEstimate {
  std::vector<MemoryTerm> terms;
  double total() const;        ///< [B]
  std::string table() const;   ///< one line per term, largest first, in MB/GB
};

/// Upper-end estimate of the peak resident memory of `terracut run` for this scene [B]:
/// grid block tables and the dense blocks of one surface layer (two blocks per column, times
/// 2 for carving and meshing), particles.max_count particles (particleBytes), the timing rows
/// kept in memory (kTimingBytesPerStep per step; forces.json is streamed), the renderer's buffers, and the terrain's and tool's assets (a heightmap's pixels
/// from its header, an OBJ's vertices and triangles counted in one pass).
MemoryEstimate estimateMemory(const Scene& scene, bool log_slices, bool render);

/// Bytes per step kept in memory [B]: the step's timings (a double per phase in per-phase
/// columns, at most 9 phases) and, at the end, timings.json's document and its text. Measured
/// (peak RSS of 10^5 and 3 x 10^5 steps, 7 phases): 456 B per step, about 65 B per phase; 9
/// phases, rounded up. Until 2026-12-25 the rows were maps (1.06 kB per step against the 256 B
/// charged here). forces.json itself is streamed to disk.
constexpr double kTimingBytesPerStep = 640.0;

/// Bytes per particle of particles.max_count: kParticleByteMetres / r (r = particles.radius
/// [m]), within [kMinParticleBytes, kMaxParticleBytes]. Measured on 2026-12-25 (peak RSS of
/// experiments/flat_cut.json with particles, over the run without them, per particle
/// spawned): 22-29 kB at r = 0.1 m, 47-51 kB at 0.05, 141 kB at 0.02, 267 kB at 0.01 (at dx
/// 0.05 and 0.1 m alike: it follows r, not dx), and 208-330 kB at 0.002 m, where it no longer
/// grows; 3000 / r up to 400 kB covers each. Until then 1.5 kB was charged whatever the
/// radius, so a run of 2 x 10^5 particles of 2 mm was estimated at 288 MiB, accepted, and
/// killed by the kernel at 24 GB.
constexpr double kParticleByteMetres = 3.0e3;  ///< [B m]
constexpr double kMinParticleBytes = 1.5e3;     ///< the Bullet body alone [B]
constexpr double kMaxParticleBytes = 4.0e5;     ///< [B]
/// The charge per particle [B] for a radius r [m].
double particleBytes(double radius);

/// Physical memory of the machine [B] (0 when unknown).
double physicalMemoryBytes();
/// Default --max-memory: half the physical memory (8 GiB when unknown) [B].
double defaultMemoryBudget();
/// In powers of 1024, as parseBytes reads them, to 3 significant digits: "1.5 GiB", "320 MiB",
/// "1 KiB", "512 B".
std::string formatBytes(double bytes);
/// The units parseBytes takes, as its error message, --help and docs/hostile_input.md list them.
inline constexpr const char* kByteUnits =
    "no unit or B for bytes; K, M, G or T, also written KB, MB, GB, TB or KiB, MiB, GiB, TiB (and k, kB), "
    "all powers of 1024";
/// Parse "2G", "512M", "1KB", "1.5GiB", "100000" (bytes) [B]; the units of kByteUnits, case as
/// written there; throws Error naming `flag`.
double parseBytes(const std::string& text, const std::string& flag);

}  // namespace terracut
