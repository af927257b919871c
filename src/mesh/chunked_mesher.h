// Chunked, incremental marching cubes of the soil surface (docs/model.md section 7): the zero level
// set of a SparseGrid is kept as one indexed TriangleMesh per chunk of C^3 cells, and
// update() rebuilds only the chunks that a changed block can affect.
//
// Geometry: cells of chunk c cover vertices [C c, C c + C] on each axis, so a chunk reads the
// first vertex layer of its upper neighbours. Only cells whose eight corners lie inside the
// grid are meshed (the soil is left open at the grid boundary, where get() would read air).
// One vertex per sign-changing grid edge of the chunk, shared by the triangles of that chunk;
// vertices on chunk seams are duplicated in both neighbours with bit-identical positions and
// normals, because both compute them from the same grid values in the same order.
// Normals: central differences of the grid at the edge's two vertices (one-sided at the grid
// boundary), linearly interpolated to the vertex (trilinear interpolation restricted to a
// grid edge), normalised, pointing into the air. The triangle tables are those of
// polygonizeCell() (marching_cubes.h), so the mesh and the slope estimator agree per cell.
//
// Change tracking: the mesher keeps the version of every block it has seen and a copy of the
// values it meshed (uniform blocks as one state, dense blocks as 8^3 floats: memory follows
// the grid's dense storage). For a block whose version moved, the copy gives the box of the
// vertices that really changed; a chunk reads vertices [C c - 1, C c + C + 1] (the gradient
// stencil) and is rebuilt when that box overlaps its range. Block-level tracking alone would
// rebuild up to 3 chunks per axis around every touched block. Chunks whose cells lie entirely
// in uniform blocks of one state produce no triangles and are skipped without per-cell work.
//
// Determinism: chunks are kept in a std::map ordered by ChunkKey (z, then y, then x), cells
// are visited z-major, so the meshes and every list are independent of history: an
// incremental update gives the same bytes as a full rebuild of the same grid.
#pragma once

#include <cmath>

#include <cstdint>
#include <map>
#include <vector>

#include "core/types.h"
#include "levelset/sparse_grid.h"
#include "mesh/triangle_mesh.h"

namespace terracut {

/// Integer chunk coordinates: chunk (x, y, z) holds cells [C x, C x + C) x ... .
struct ChunkKey {
  int x = 0, y = 0, z = 0;
  friend bool operator==(const ChunkKey& a, const ChunkKey& b) = default;
  /// z-major order (z, then y, then x), the order of every list the mesher returns.
  friend bool operator<(const ChunkKey& a, const ChunkKey& b) {
    if (a.z != b.z) return a.z < b.z;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  }
};

/// What the last update() or fullRebuild() did (for benchmarks and timings).
struct MeshUpdateStats {
  int blocks_changed = 0;      ///< blocks whose version changed since the previous update
  int blocks_differing = 0;    ///< of those, blocks with at least one value changed
  int chunks_rebuilt = 0;      ///< chunks re-meshed, uniform ones included
  int chunks_uniform = 0;      ///< of those, skipped as all-uniform (no per-cell work)
  int chunks_changed = 0;      ///< chunks whose mesh differs from before (= changedChunks().size())
  int64_t cells_visited = 0;   ///< cells classified in the re-meshed chunks
};

class ChunkedMesher {
 public:
  /// Cells per chunk edge, chosen with bench/bench_mesh.cpp (flat ground 10 x 8 x 3 m at
  /// dx = 0.05, blade step of 5 m x 0.1 m x 0.6 m): incremental update median 0.37 ms with
  /// C = 8 against 0.57 ms with C = 16 (max 0.90 against 1.34 ms); full meshing is about the
  /// same. C = 16 gives ~6x fewer chunks (260 against 1500 non-empty on that ground), which
  /// matters to consumers with a per-chunk cost (draw calls, collision shapes).
  static constexpr int kDefaultChunkCells = 8;

  /// chunk_cells: C, cells per chunk edge, in [2, 64].
  explicit ChunkedMesher(int chunk_cells = kDefaultChunkCells);

  /// Re-mesh the chunks affected by blocks whose version changed since the last call (a full
  /// rebuild on the first call, or when the grid's origin, spacing or size differ from the
  /// previous grid's). One mesher follows one grid: for another grid object with the same
  /// geometry call fullRebuild().
  void update(const SparseGrid& grid);
  /// Re-mesh every chunk and record every block version.
  void fullRebuild(const SparseGrid& grid);

  /// The point the chunk meshes' positions are relative to (world = position + this),
  /// SparseGrid::floatOrigin of the grid's origin: 0 within 512 m of the world origin. The
  /// positions are floats, whose step is 1 m at 10^7 m: meshed in world coordinates, a grid
  /// moved 10^7 m away rendered torn apart (docs/hostile_input.md "Unusual valid scenes").
  const Vec3& positionOrigin() const { return position_origin_; }

  /// Mesh of a chunk; nullptr when the chunk has no triangles. The pointer (and the mesh's
  /// arrays) stay valid until an update lists that chunk in changedChunks().
  const TriangleMesh* chunkMesh(const ChunkKey& key) const;
  /// Chunks whose mesh changed in the last update()/fullRebuild(), sorted; includes chunks
  /// that became empty (chunkMesh() then returns nullptr) and chunks that appeared.
  const std::vector<ChunkKey>& changedChunks() const { return changed_; }
  /// Every non-empty chunk, in ChunkKey order.
  const std::map<ChunkKey, TriangleMesh>& chunks() const { return chunks_; }

  /// All chunks concatenated in ChunkKey order (seam vertices stay duplicated).
  TriangleMesh merged() const;
  size_t triangleCount() const { return triangle_count_; }   ///< over all chunks
  size_t vertexCount() const;                                 ///< over all chunks

  int chunkCells() const { return chunk_cells_; }
  /// Chunks per axis of the current grid (zero before the first update).
  const Vec3i& chunkDims() const { return chunk_dims_; }
  /// World box of a chunk's cells [m].
  Aabb chunkBounds(const ChunkKey& key) const;
  const MeshUpdateStats& lastStats() const { return stats_; }

 private:
  void reset(const SparseGrid& grid);
  /// Compare a block with the copy last meshed, refresh the copy, and mark the chunks that
  /// read a changed vertex. Returns false when no value changed.
  bool diffBlock(const SparseGrid& grid, int bi, int bj, int bk);
  void markChunks(const Vec3i& lo, const Vec3i& hi);
  void rebuildMarked(const SparseGrid& grid);
  /// Mesh one chunk into `out`; returns false (and leaves out empty) for uniform chunks.
  bool meshChunk(const SparseGrid& grid, const ChunkKey& key, TriangleMesh& out);
  // The phases of meshChunk(), in order.
  bool uniformChunk(const SparseGrid& grid, const Vec3i& first, const Vec3i& cells) const;
  void gather(const SparseGrid& grid, const Vec3i& first);
  void gatherSigns();
  void polygonize(const Vec3i& first, const Vec3i& cells, TriangleMesh& out);
  uint32_t edgeVertex(const Vec3i& first, int axis, int vi, int vj, int vk,
                      TriangleMesh& out) const;

  int chunk_cells_;
  bool initialised_ = false;
  Vec3 origin_ = Vec3::Zero();       ///< grid origin [m]
  Vec3 position_origin_ = Vec3::Zero();  ///< what the mesh positions are relative to [m]
  double dx_ = 0.0;                  ///< grid spacing [m]
  Vec3i dims_ = Vec3i::Zero();       ///< grid vertices per axis
  Vec3i block_dims_ = Vec3i::Zero();
  Vec3i chunk_dims_ = Vec3i::Zero();
  uint64_t seen_grid_version_ = 0;
  uint64_t cursor_ = 0;                  ///< grid change-log position of the last update
  bool cursor_valid_ = false;
  std::vector<int32_t> changed_blocks_;  ///< scratch
  std::vector<uint32_t> seen_versions_;  ///< per block, x fastest
  std::vector<int32_t> seen_slot_;       ///< per block: copy slot >= 0, -1 air, -2 soil
  std::vector<float> seen_values_;       ///< copies of dense blocks, kBlockVolume floats each
  std::vector<int32_t> free_seen_slots_;
  std::vector<uint8_t> dirty_;           ///< per chunk, x fastest
  std::vector<ChunkKey> dirty_list_;
  std::map<ChunkKey, TriangleMesh> chunks_;
  std::vector<ChunkKey> changed_;
  size_t triangle_count_ = 0;
  MeshUpdateStats stats_;

  // Scratch, reused between chunks: values of vertices [C c - 1, C c + C + 1] (clamped to the
  // grid), the blocks they come from, and the vertex index of each grid edge of the chunk
  // (axis-major; ~0 = none yet) with the list of the entries set.
  std::vector<float> values_;
  std::vector<const float*> block_ptr_;
  std::vector<float> block_value_;
  std::vector<uint8_t> signs_;
  std::vector<uint32_t> edge_vertex_;
  std::vector<uint32_t> used_edges_;
};

}  // namespace terracut
