// SparseGrid: storage, clamping, versions, compaction, memory (src/levelset/sparse_grid.*).
#include <doctest/doctest.h>

#include <utility>
#include <vector>

#include "core/error.h"
#include "levelset/sparse_grid.h"

using namespace terracut;
using BS = SparseGrid::BlockState;

TEST_CASE("sparse grid: dimensions follow ceil((max - min) / dx) + 1, the last vertex at or past max") {
  SparseGrid g(Vec3(-1, 0, 0), Vec3(1, 0.5, 0.3), 0.1);
  CHECK(g.dims() == Vec3i(21, 6, 4));
  CHECK(g.blockDims() == Vec3i(3, 1, 1));
  CHECK(g.position(20, 5, 3).isApprox(Vec3(1, 0.5, 0.3), 1e-12));
  CHECK_THROWS_AS(SparseGrid(Vec3(0, 0, 0), Vec3(1, 1, 1), 0.0), Error);
  CHECK_THROWS_AS(SparseGrid(Vec3(0, 0, 0), Vec3(1, -1, 1), 0.1), Error);
  // Extents that are not a whole number of cells: 1.03 m and 0.25 m at 0.1 m are 10.3 and
  // 2.5 cells, so 12 and 4 vertices, the last at -1.03 + 1.1 = 0.07 m and 0.3 m (floor gave
  // 11 and 3: the grid ended at -0.03 and 0.2 m, short of max, and a ground at max z = 0 lay
  // outside it).
  SparseGrid h(Vec3(0, 0, -1.03), Vec3(0.25, 1, 0), 0.1);
  CHECK(h.dims() == Vec3i(4, 11, 12));
  CHECK(h.position(3, 10, 11).isApprox(Vec3(0.3, 1.0, 0.07), 1e-12));
  CHECK(SparseGrid::vertexCount(1.03, 0.1) == 12.0);
  CHECK(SparseGrid::vertexCount(1.0, 0.1) == 11.0);       // a whole number of cells: as before
  CHECK(SparseGrid::vertexCount(0.3, 0.1) == 4.0);        // 2.9999999999999996 cells
  CHECK(SparseGrid::vertexCount(1.0 + 1e-12, 0.1) == 11.0);  // round-off is no extra cell
}

TEST_CASE("sparse grid: starts as air, out-of-grid reads are air") {
  SparseGrid g(Vec3(0, 0, 0), Vec3(1, 1, 1), 0.1);
  const float fdx = float(g.dx());
  CHECK(g.get(0, 0, 0) == fdx);
  CHECK(g.get(10, 10, 10) == fdx);
  CHECK(g.get(-1, 0, 0) == fdx);
  CHECK(g.get(0, 11, 0) == fdx);
  CHECK(g.get(0, 0, 1000) == fdx);
  CHECK(g.denseBlockCount() == 0);
  // Writes outside the grid are ignored.
  CHECK(g.set(11, 0, 0, -1.0f) == fdx);
  CHECK(g.get(11, 0, 0) == fdx);
  CHECK(g.denseBlockCount() == 0);
}

TEST_CASE("sparse grid: set clamps to the band, returns the previous value, densifies lazily") {
  SparseGrid g(Vec3(0, 0, 0), Vec3(1, 1, 1), 0.1);
  const float fdx = float(g.dx());
  // Writing the block's uniform value keeps it uniform.
  CHECK(g.set(3, 3, 3, 5.0f) == fdx);
  CHECK(g.blockState(0, 0, 0) == BS::Air);
  CHECK(g.denseBlockCount() == 0);
  CHECK(g.set(3, 3, 3, 0.02f) == fdx);
  CHECK(g.blockState(0, 0, 0) == BS::Dense);
  CHECK(g.get(3, 3, 3) == 0.02f);
  CHECK(g.get(3, 3, 4) == fdx);  // the rest of the block keeps the uniform value
  CHECK(g.set(3, 3, 3, -7.0f) == 0.02f);
  CHECK(g.get(3, 3, 3) == -fdx);
  // Partial block on the far face (vertex 10 lives in block 1, which holds 3 vertices).
  g.set(10, 10, 10, -0.03f);
  CHECK(g.get(10, 10, 10) == -0.03f);
  CHECK(g.blockState(1, 1, 1) == BS::Dense);
  CHECK(g.denseBlockCount() == 2);
}

TEST_CASE("sparse grid: versions change exactly when a value changes") {
  SparseGrid g(Vec3(0, 0, 0), Vec3(1, 1, 1), 0.1);
  const uint32_t v0 = g.blockVersion(0, 0, 0);
  const uint64_t g0 = g.version();
  g.set(1, 1, 1, 0.1f);  // equals the uniform air value: no change
  CHECK(g.blockVersion(0, 0, 0) == v0);
  CHECK(g.version() == g0);
  g.set(1, 1, 1, 0.01f);
  const uint32_t v1 = g.blockVersion(0, 0, 0);
  CHECK(v1 != v0);
  CHECK(g.version() != g0);
  g.set(1, 1, 1, 0.01f);  // same value again
  CHECK(g.blockVersion(0, 0, 0) == v1);
  CHECK(g.blockVersion(1, 0, 0) == 0u);  // other blocks untouched
  g.setBlockUniform(1, 0, 0, BS::Soil);
  CHECK(g.blockVersion(1, 0, 0) != 0u);
  CHECK(g.get(9, 0, 0) == -float(g.dx()));
  float* d = g.denseBlock(1, 1, 0);
  const uint32_t before = g.blockVersion(1, 1, 0);
  d[0] = -0.05f;
  g.touchBlock(1, 1, 0);
  CHECK(g.blockVersion(1, 1, 0) != before);
  CHECK(g.get(8, 8, 0) == -0.05f);
  CHECK_THROWS_AS(g.setBlockUniform(0, 0, 0, BS::Dense), Error);
}

TEST_CASE("sparse grid: touchBlock(..., times) is that many touchBlock calls in a row") {
  // The two-lane carve bumps a block once per run of its column segments with a count
  // (src/levelset/carve.cpp): the block's version, the grid's version and the change log
  // must come out as from the single calls.
  SparseGrid a(Vec3(0, 0, 0), Vec3(2, 2, 2), 0.1), b(Vec3(0, 0, 0), Vec3(2, 2, 2), 0.1);
  const uint64_t cursor_a = a.changeCursor(), cursor_b = b.changeCursor();
  const std::vector<std::pair<Vec3i, uint32_t>> runs = {{Vec3i(0, 0, 0), 3}, {Vec3i(1, 0, 0), 1}, {Vec3i(1, 0, 0), 2},
                                                        {Vec3i(0, 1, 2), 0}, {Vec3i(0, 0, 0), 5}};
  for (const auto& [blk, times] : runs) {
    a.touchBlock(blk.x(), blk.y(), blk.z(), times);
    for (uint32_t t = 0; t < times; ++t) b.touchBlock(blk.x(), blk.y(), blk.z());
  }
  CHECK(a.version() == 11);
  CHECK(a.version() == b.version());
  CHECK(a.blockVersion(0, 0, 0) == 8);
  CHECK(a.blockVersion(1, 0, 0) == 3);
  CHECK(a.blockVersion(0, 1, 2) == 0);
  CHECK(a.changeCursor() - cursor_a == 3);  // blocks (0,0,0), (1,0,0), (0,0,0): runs logged once
  CHECK(a.changeCursor() - cursor_a == b.changeCursor() - cursor_b);
  std::vector<int32_t> ca, cb;
  REQUIRE(a.changedBlocksSince(cursor_a, ca));
  REQUIRE(b.changedBlocksSince(cursor_b, cb));
  CHECK(ca == cb);
  CHECK(ca.size() == 2);
}

TEST_CASE("sparse grid: a write to the last logged block after a cursor is found from that cursor") {
  // A consumer reads the log, then the same block changes again (a particle merging where
  // the last write went): the change must be in the log after the consumer's cursor.
  SparseGrid g(Vec3(0, 0, 0), Vec3(2, 2, 2), 0.1);
  g.set(3, 3, 3, 0.01f);
  const uint64_t cursor = g.changeCursor();
  g.set(4, 3, 3, -0.01f);  // the same block (0, 0, 0)
  g.set(5, 3, 3, -0.01f);  // and again: one entry for the run
  std::vector<int32_t> out;
  REQUIRE(g.changedBlocksSince(cursor, out));
  CHECK(out == std::vector<int32_t>{0});
  CHECK(g.changeCursor() - cursor == 1);
  // An unchanged value is no write: nothing logged.
  const uint64_t again = g.changeCursor();
  g.set(5, 3, 3, -0.01f);
  REQUIRE(g.changedBlocksSince(again, out));
  CHECK(out.empty());
}

TEST_CASE("sparse grid: compact turns uniform dense blocks back into flags, values unchanged") {
  SparseGrid g(Vec3(0, 0, 0), Vec3(2, 2, 2), 0.1);  // 21^3 vertices, 3^3 blocks
  const float fdx = float(g.dx());
  // Block (0,0,0): all soil through set(); block (1,0,0): one surface value; block (2,2,2)
  // (partial, 5^3 vertices in grid): all soil.
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) g.set(i, j, k, -1.0f);
  g.set(9, 1, 1, 0.0f);
  for (int k = 16; k < 21; ++k)
    for (int j = 16; j < 21; ++j)
      for (int i = 16; i < 21; ++i) g.set(i, j, k, -fdx);
  // Block (0,1,0): dense but all air again.
  g.set(0, 8, 0, 0.05f);
  g.set(0, 8, 0, fdx);
  CHECK(g.denseBlockCount() == 4);
  const uint32_t ver = g.blockVersion(0, 0, 0);
  g.compact();
  CHECK(g.blockState(0, 0, 0) == BS::Soil);
  CHECK(g.blockState(1, 0, 0) == BS::Dense);
  CHECK(g.blockState(0, 1, 0) == BS::Air);
  CHECK(g.denseBlockCount() == 1);
  CHECK(g.blockVersion(0, 0, 0) == ver);  // compaction changes no value
  CHECK(g.get(7, 7, 7) == -fdx);
  CHECK(g.get(9, 1, 1) == 0.0f);
  CHECK(g.get(20, 20, 20) == -fdx);
  CHECK(g.get(21, 20, 20) == fdx);  // still air outside
  // Freed slots are reused before the storage grows.
  const size_t mem = g.memoryBytes();
  g.set(0, 0, 0, 0.0f);
  g.set(0, 8, 0, 0.0f);
  CHECK(g.denseBlockCount() == 3);
  CHECK(g.memoryBytes() == mem);
}

TEST_CASE("sparse grid: memory scales with the dense block count, not the box") {
  SparseGrid g(Vec3(0, 0, 0), Vec3(6.35, 6.35, 6.35), 0.05);  // 128^3 vertices, 16^3 blocks
  const size_t base = g.memoryBytes();
  // Block table only: index + version per block, well under the dense storage of one slab.
  CHECK(base <= size_t(16 * 16 * 16) * 8 + 64);
  g.reserveDenseBlocks(100);
  for (int b = 0; b < 100; ++b) g.set((b % 16) * 8, ((b / 16) % 16) * 8, 0, 0.0f);
  CHECK(g.denseBlockCount() == 100);
  const size_t block_bytes = SparseGrid::kBlockVolume * sizeof(float);
  // The change log, reserved at the first change, is counted too.
  const size_t log_bytes = SparseGrid::kChangeLogCapacity * sizeof(int32_t);
  CHECK(g.memoryBytes() >= base + 100 * block_bytes + log_bytes);
  CHECK(g.memoryBytes() <= base + 100 * block_bytes + log_bytes + 64);  // reserved exactly
  CHECK(g.get(0, 0, 0) == 0.0f);
  CHECK(g.get(1, 0, 0) == float(g.dx()));
}

TEST_CASE("sparse grid: a full change log keeps its newer half, cursors before it report false") {
  // Blocks 0 and 1 written in turn: every write logs an entry (the log merges only repeats of
  // the block just logged). A cursor taken just before the log fills must still be served
  // after it has overflowed; the first one must not.
  SparseGrid g(Vec3(0, 0, 0), Vec3(1.55, 0.35, 0.35), 0.05);  // 32 x 8 x 8 vertices: 4 x 1 x 1 blocks
  const uint64_t start = g.changeCursor();
  const size_t cap = SparseGrid::kChangeLogCapacity;
  uint64_t recent = 0;
  for (size_t n = 0; n < cap + cap / 8; ++n) {
    if (n == cap - 10) recent = g.changeCursor();
    g.set(n % 2 ? 8 : 0, 0, 0, (n / 2) % 2 ? 0.01f : -0.01f);  // each block's value flips on every visit
  }
  g.set(24, 0, 0, 0.01f);  // block 3, once
  CHECK(g.changeCursor() - start == cap + cap / 8 + 1);
  std::vector<int32_t> out;
  CHECK_FALSE(g.changedBlocksSince(start, out));  // dropped with the older half
  REQUIRE(g.changedBlocksSince(recent, out));     // kept (a log emptied when full would drop it)
  CHECK(out == std::vector<int32_t>{0, 1, 3});
  REQUIRE(g.changedBlocksSince(g.changeCursor() - 1, out));
  CHECK(out == std::vector<int32_t>{3});
}
