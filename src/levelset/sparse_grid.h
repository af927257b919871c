// Sparse storage of the soil signed distance field f_s on a uniform grid (paper, section
// "Modeling Terrain Deformations"). Values are clamped to the band [-dx, dx], so almost all
// of a site is exactly -dx (soil) or +dx (air): the grid is tiled into blocks of
// kBlock^3 vertices, and a block is either uniform (one flag, no storage) or dense (kBlock^3
// floats). Storage therefore scales with the surface area, not with the box volume.
//
// Conventions (docs/model.md section 1): negative inside soil, positive in air. Vertex (i, j, k) sits
// at origin + dx * (i, j, k); vertices outside the grid read as air (+dx).
//
// Change tracking: every block carries a version number that is bumped whenever one of its
// values changes; consumers (the mesher, the particle terrain) remember the versions they
// have seen and rebuild only what changed.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/types.h"

namespace terracut {

class SparseGrid {
 public:
  static constexpr int kBlock = 8;  ///< vertices per block edge
  static constexpr int kBlockVolume = kBlock * kBlock * kBlock;

  enum class BlockState : uint8_t { Air, Soil, Dense };

  /// Grid covering [min, max] with spacing dx [m]; the vertex count per axis is
  /// vertexCount(max - min, dx). Every block starts as uniform air.
  SparseGrid(const Vec3& min, const Vec3& max, double dx);

  /// Vertices along an axis of the given extent [m] at spacing dx [m]: ceil(extent / dx) + 1
  /// (to 1e-9 of a cell), so that the last vertex reaches the extent's end and grid.max lies
  /// inside the grid. With floor, an extent that is not a whole number of cells ended the grid
  /// up to a cell short of grid.max: a ground at grid.max z lay above the top vertex layer,
  /// outside the grid, and the cut had no surface to fit (no force at all, or none in some
  /// steps; docs/hostile_input.md "Unusual valid scenes").
  static double vertexCount(double extent, double dx) { return std::ceil(extent / dx - 1e-9) + 1.0; }

  /// The point float copies of a grid's positions are taken relative to (the soil mesh, the
  /// frame, the particles' Bullet world): per axis the multiple of kFloatOriginStep nearest the
  /// grid's origin, 0 for a grid within 512 m of the world origin. A float's step is 1 m at
  /// 10^7 m; 1024 is a power of two, so that lines every 1 or 0.25 m drawn from the relative
  /// positions fall where they fall in world coordinates.
  static constexpr double kFloatOriginStep = 1024.0;
  static Vec3 floatOrigin(const Vec3& grid_origin) {
    Vec3 o;
    for (int a = 0; a < 3; ++a) o[a] = kFloatOriginStep * std::round(grid_origin[a] / kFloatOriginStep);
    return o;
  }

  double dx() const { return dx_; }                 ///< grid spacing [m]
  const Vec3& origin() const { return origin_; }     ///< position of vertex (0,0,0) [m]
  const Vec3i& dims() const { return dims_; }        ///< vertex count per axis
  const Vec3i& blockDims() const { return block_dims_; }  ///< block count per axis

  /// Per component origin + dx index, the value of `origin_ + dx_ * Vec3(i, j, k)`; formed
  /// without that temporary, which g++ 12 built with two 8-byte stores and read back with one
  /// 16-byte load (a store-forwarding stall per call; docs/performance.md "Store-forwarding
  /// stalls").
  Vec3 position(int i, int j, int k) const {
    return Vec3(origin_.x() + dx_ * double(i), origin_.y() + dx_ * double(j), origin_.z() + dx_ * double(k));
  }
  bool inside(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < dims_.x() && j < dims_.y() && k < dims_.z();
  }

  /// Value at a vertex [m]; +dx outside the grid.
  float get(int i, int j, int k) const {
    if (!inside(i, j, k)) return fdx_;
    const int32_t s = block_index_[blockId(i / kBlock, j / kBlock, k / kBlock)];
    if (s == kAirSlot) return fdx_;
    if (s == kSoilSlot) return -fdx_;
    const int li = i % kBlock, lj = j % kBlock, lk = k % kBlock;
    return dense_[size_t(s) * kBlockVolume + size_t((lk * kBlock + lj) * kBlock + li)];
  }
  /// Store a value [m], clamped to [-dx, dx]. Densifies a uniform block only when the value
  /// differs from the block's uniform value; bumps the block version when the value changes.
  /// Returns the previous value.
  float set(int i, int j, int k, float value);

  /// Set a whole block to uniform air or soil (releases its dense storage).
  void setBlockUniform(int bi, int bj, int bk, BlockState state);
  // The block accessors are inline: the carve and the slope march call them per block
  // column and per page (docs/performance.md).
  BlockState blockState(int bi, int bj, int bk) const {
    const int32_t s = block_index_[blockId(bi, bj, bk)];
    return s == kAirSlot ? BlockState::Air : (s == kSoilSlot ? BlockState::Soil : BlockState::Dense);
  }
  /// Dense values of a block (x fastest, then y, then z), nullptr when uniform.
  const float* blockData(int bi, int bj, int bk) const {
    const int32_t s = block_index_[blockId(bi, bj, bk)];
    return s >= 0 ? dense_.data() + size_t(s) * kBlockVolume : nullptr;
  }
  /// Mutable dense values; densifies the block first. The caller must call touchBlock().
  float* denseBlock(int bi, int bj, int bk) {
    const int32_t s = block_index_[blockId(bi, bj, bk)];
    return s >= 0 ? dense_.data() + size_t(s) * kBlockVolume : densify(bi, bj, bk);
  }
  /// Bump the version of a block after writing to denseBlock().
  void touchBlock(int bi, int bj, int bk) { bump(blockId(bi, bj, bk)); }
  /// The same as `times` calls of touchBlock(bi, bj, bk) one after another.
  void touchBlock(int bi, int bj, int bk, uint32_t times) { bump(blockId(bi, bj, bk), times); }
  uint32_t blockVersion(int bi, int bj, int bk) const { return block_version_[blockId(bi, bj, bk)]; }
  /// Incremented whenever any block changes.
  uint64_t version() const { return version_; }

  /// Change log, so that consumers need not scan every block of a large site each step:
  /// changeCursor() marks the present; changedBlocksSince(cursor, out) fills `out` with the
  /// linear ids (x fastest) of the blocks changed since, sorted and unique, and returns
  /// false when the log no longer reaches back that far (the consumer then scans all
  /// blocks by version). changeCursor() is const but records its mark in the grid
  /// (cursor_mark_): like a write, it must not run concurrently with another call on the same
  /// grid (every caller today, the volume tracker and the mesher, runs on the step's thread).
  uint64_t changeCursor() const {
    cursor_mark_ = log_base_ + change_log_.size();
    return cursor_mark_;
  }
  bool changedBlocksSince(uint64_t cursor, std::vector<int32_t>& out) const;
  /// Entries the log holds at most (256 kB). A full log drops its older half, so a consumer
  /// that reads it every step or every few frames stays within it; its storage is allocated
  /// once and reused, so that a long run's steps do not fault in fresh pages for it (a fault
  /// costs microseconds on a virtual machine; docs/performance.md).
  static constexpr size_t kChangeLogCapacity = size_t(1) << 16;

  /// Convert dense blocks whose values are all exactly -dx or all exactly +dx back to
  /// uniform blocks (frees memory after large cuts). Does not change any value.
  void compact();

  /// Reserve storage for n dense blocks in total, so that a bulk fill (fillGrid) allocates
  /// once instead of growing geometrically (which can leave up to 2x unused capacity).
  void reserveDenseBlocks(size_t n);

  size_t denseBlockCount() const;
  /// Bytes held by the grid: block table, dense storage, its free list and the change log
  /// (kChangeLogCapacity entries, reserved at the first change).
  size_t memoryBytes() const;

 private:
  // implementation detail: see sparse_grid.cpp
  static constexpr int32_t kAirSlot = -1;   ///< block_index_ of a uniform air block
  static constexpr int32_t kSoilSlot = -2;  ///< block_index_ of a uniform soil block
  size_t blockId(int bi, int bj, int bk) const {
    return (size_t(bk) * size_t(block_dims_.y()) + size_t(bj)) * size_t(block_dims_.x()) + size_t(bi);
  }
  float* densify(int bi, int bj, int bk);  ///< denseBlock() of a uniform block
  double dx_;
  float fdx_;
  Vec3 origin_;
  Vec3i dims_;
  Vec3i block_dims_;
  std::vector<int32_t> block_index_;   ///< per block: >= 0 dense slot, -1 air, -2 soil
  std::vector<uint32_t> block_version_;
  std::vector<float> dense_;           ///< dense slots, kBlockVolume floats each
  std::vector<int32_t> free_slots_;
  uint64_t version_ = 0;
  std::vector<int32_t> change_log_;    ///< block ids in the order they changed
  uint64_t log_base_ = 0;              ///< entries dropped from the front of the log
  /// The latest changeCursor() [absolute log position]: a write to the block of the last
  /// entry is logged again when that entry lies before it, or a consumer holding that cursor
  /// would not see the write.
  mutable uint64_t cursor_mark_ = 0;
  void bump(size_t block, uint32_t times = 1);
};

}  // namespace terracut
