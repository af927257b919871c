#include "mesh/chunked_mesher.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "mesh/marching_cubes.h"

namespace terracut {

namespace {

constexpr int kB = SparseGrid::kBlock;

int floorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

bool sameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  return a.indices == b.indices && a.positions == b.positions && a.normals == b.normals;
}

}  // namespace

ChunkedMesher::ChunkedMesher(int chunk_cells) : chunk_cells_(chunk_cells) {
  if (chunk_cells < 2 || chunk_cells > 64)
    throw Error("ChunkedMesher: chunk_cells must be in [2, 64], got " + std::to_string(chunk_cells));
  const int n = chunk_cells + 3;  // cells' vertices plus one gradient layer on each side
  values_.resize(size_t(n) * n * n);
  const int m = chunk_cells + 1;
  edge_vertex_.assign(3 * size_t(m) * m * m, ~0u);
}

const TriangleMesh* ChunkedMesher::chunkMesh(const ChunkKey& key) const {
  const auto it = chunks_.find(key);
  return it == chunks_.end() ? nullptr : &it->second;
}

size_t ChunkedMesher::vertexCount() const {
  size_t n = 0;
  for (const auto& [key, mesh] : chunks_) n += mesh.positions.size();
  return n;
}

TriangleMesh ChunkedMesher::merged() const {
  TriangleMesh out;
  out.positions.reserve(vertexCount());
  out.normals.reserve(vertexCount());
  out.indices.reserve(3 * triangle_count_);
  for (const auto& [key, mesh] : chunks_) {
    const uint32_t base = uint32_t(out.positions.size());
    out.positions.insert(out.positions.end(), mesh.positions.begin(), mesh.positions.end());
    out.normals.insert(out.normals.end(), mesh.normals.begin(), mesh.normals.end());
    for (const uint32_t i : mesh.indices) out.indices.push_back(base + i);
  }
  return out;
}

Aabb ChunkedMesher::chunkBounds(const ChunkKey& key) const {
  Aabb box;
  const Vec3i k(key.x, key.y, key.z);
  for (int a = 0; a < 3; ++a) {
    const int lo = chunk_cells_ * k[a];
    const int hi = std::min(lo + chunk_cells_, dims_[a] - 1);
    box.lo[a] = origin_[a] + dx_ * lo;
    box.hi[a] = origin_[a] + dx_ * hi;
  }
  return box;
}

// Take the grid's geometry, record every block version as seen and mark every chunk dirty.
// Meshes of a grid with the same geometry are kept, so that changedChunks() can still tell
// which chunks a full rebuild actually changed.
void ChunkedMesher::reset(const SparseGrid& grid) {
  const bool same = initialised_ && grid.dims() == dims_ && grid.dx() == dx_ && grid.origin() == origin_;
  if (!same) {
    for (const auto& [key, mesh] : chunks_) changed_.push_back(key);
    chunks_.clear();
    triangle_count_ = 0;
  }
  origin_ = grid.origin();
  position_origin_ = SparseGrid::floatOrigin(origin_);
  dx_ = grid.dx();
  dims_ = grid.dims();
  block_dims_ = grid.blockDims();
  for (int a = 0; a < 3; ++a) chunk_dims_[a] = std::max(0, (dims_[a] - 1 + chunk_cells_ - 1) / chunk_cells_);
  const size_t nb = size_t(block_dims_.x()) * block_dims_.y() * block_dims_.z();
  seen_versions_.resize(nb);
  seen_slot_.assign(nb, -1);
  seen_values_.clear();
  free_seen_slots_.clear();
  size_t b = 0;
  for (int bk = 0; bk < block_dims_.z(); ++bk)
    for (int bj = 0; bj < block_dims_.y(); ++bj)
      for (int bi = 0; bi < block_dims_.x(); ++bi, ++b) {
        seen_versions_[b] = grid.blockVersion(bi, bj, bk);
        if (const float* data = grid.blockData(bi, bj, bk)) {
          seen_slot_[b] = int32_t(seen_values_.size() / SparseGrid::kBlockVolume);
          seen_values_.insert(seen_values_.end(), data, data + SparseGrid::kBlockVolume);
        } else if (grid.blockState(bi, bj, bk) == SparseGrid::BlockState::Soil) {
          seen_slot_[b] = -2;
        }
      }
  seen_grid_version_ = grid.version();
  cursor_ = grid.changeCursor();
  cursor_valid_ = true;
  dirty_.assign(size_t(chunk_dims_.x()) * chunk_dims_.y() * chunk_dims_.z(), 1);
  dirty_list_.clear();
  for (int z = 0; z < chunk_dims_.z(); ++z)
    for (int y = 0; y < chunk_dims_.y(); ++y)
      for (int x = 0; x < chunk_dims_.x(); ++x) dirty_list_.push_back({x, y, z});
  initialised_ = true;
}

void ChunkedMesher::fullRebuild(const SparseGrid& grid) {
  changed_.clear();
  stats_ = {};
  reset(grid);
  stats_.blocks_changed = int(seen_versions_.size());
  rebuildMarked(grid);
}

void ChunkedMesher::update(const SparseGrid& grid) {
  const bool same = initialised_ && grid.dims() == dims_ && grid.dx() == dx_ && grid.origin() == origin_;
  if (!same) {
    fullRebuild(grid);
    return;
  }
  changed_.clear();
  stats_ = {};
  if (grid.version() != seen_grid_version_) {
    auto visit = [&](size_t b, int bi, int bj, int bk) {
      const uint32_t v = grid.blockVersion(bi, bj, bk);
      if (v == seen_versions_[b]) return;
      seen_versions_[b] = v;
      ++stats_.blocks_changed;
      stats_.blocks_differing += diffBlock(grid, bi, bj, bk);
    };
    // The grid's change log names the blocks to look at; without it (first update, or a
    // log that no longer reaches back) every block is compared by version.
    if (cursor_valid_ && grid.changedBlocksSince(cursor_, changed_blocks_)) {
      const int nx = block_dims_.x(), ny = block_dims_.y();
      for (const int32_t id : changed_blocks_) visit(size_t(id), id % nx, (id / nx) % ny, id / (nx * ny));
    } else {
      size_t b = 0;
      for (int bk = 0; bk < block_dims_.z(); ++bk)
        for (int bj = 0; bj < block_dims_.y(); ++bj)
          for (int bi = 0; bi < block_dims_.x(); ++bi, ++b) visit(b, bi, bj, bk);
    }
    seen_grid_version_ = grid.version();
  }
  cursor_ = grid.changeCursor();
  cursor_valid_ = true;
  rebuildMarked(grid);
}

bool ChunkedMesher::diffBlock(const SparseGrid& grid, int bi, int bj, int bk) {
  const size_t b = (size_t(bk) * block_dims_.y() + bj) * block_dims_.x() + bi;
  const float air = float(grid.dx());
  const float* cur = grid.blockData(bi, bj, bk);
  const float cur_uniform = grid.blockState(bi, bj, bk) == SparseGrid::BlockState::Soil ? -air : air;
  int32_t& slot = seen_slot_[b];
  const float* old = slot >= 0 ? seen_values_.data() + size_t(slot) * SparseGrid::kBlockVolume : nullptr;
  const float old_uniform = slot == -2 ? -air : air;

  Vec3i lo = Vec3i::Constant(kB), hi = Vec3i::Constant(-1);  // changed vertices, block-local
  if (!cur && !old) {
    if (cur_uniform != old_uniform) lo.setZero(), hi.setConstant(kB - 1);
  } else {
    for (int k = 0, l = 0; k < kB; ++k)
      for (int j = 0; j < kB; ++j)
        for (int i = 0; i < kB; ++i, ++l) {
          const float a = cur ? cur[l] : cur_uniform, o = old ? old[l] : old_uniform;
          if (a == o) continue;
          lo = lo.cwiseMin(Vec3i(i, j, k));
          hi = hi.cwiseMax(Vec3i(i, j, k));
        }
  }
  // Refresh the copy.
  if (cur) {
    if (slot < 0) {
      if (!free_seen_slots_.empty()) {
        slot = free_seen_slots_.back();
        free_seen_slots_.pop_back();
      } else {
        slot = int32_t(seen_values_.size() / SparseGrid::kBlockVolume);
        seen_values_.resize(seen_values_.size() + SparseGrid::kBlockVolume);
      }
    }
    std::copy(cur, cur + SparseGrid::kBlockVolume, seen_values_.data() + size_t(slot) * SparseGrid::kBlockVolume);
  } else {
    if (slot >= 0) free_seen_slots_.push_back(slot);
    slot = cur_uniform < 0 ? -2 : -1;
  }
  if (hi.x() < 0) return false;
  const Vec3i base(kB * bi, kB * bj, kB * bk);
  markChunks(base + lo, (base + hi).cwiseMin(dims_ - Vec3i::Ones()));
  return true;
}

// Mark every chunk whose read range [C c - 1, C c + C + 1] overlaps vertices [lo, hi].
void ChunkedMesher::markChunks(const Vec3i& lo, const Vec3i& hi) {
  int c0[3], c1[3];
  for (int a = 0; a < 3; ++a) {
    const int C = chunk_cells_;
    if (hi[a] < lo[a]) return;  // changed vertices all beyond the grid
    c0[a] = std::max(0, -floorDiv(-(lo[a] - C - 1), C));  // ceil((lo - C - 1) / C)
    c1[a] = std::min(chunk_dims_[a] - 1, floorDiv(hi[a] + 1, C));
  }
  for (int z = c0[2]; z <= c1[2]; ++z)
    for (int y = c0[1]; y <= c1[1]; ++y)
      for (int x = c0[0]; x <= c1[0]; ++x) {
        uint8_t& d = dirty_[(size_t(z) * chunk_dims_.y() + y) * chunk_dims_.x() + x];
        if (!d) {
          d = 1;
          dirty_list_.push_back({x, y, z});
        }
      }
}

void ChunkedMesher::rebuildMarked(const SparseGrid& grid) {
  std::sort(dirty_list_.begin(), dirty_list_.end());
  TriangleMesh fresh;
  for (const ChunkKey& key : dirty_list_) {
    dirty_[(size_t(key.z) * chunk_dims_.y() + key.y) * chunk_dims_.x() + key.x] = 0;
    fresh.clear();
    ++stats_.chunks_rebuilt;
    if (!meshChunk(grid, key, fresh)) ++stats_.chunks_uniform;
    const auto it = chunks_.find(key);
    if (it == chunks_.end()) {
      if (fresh.indices.empty()) continue;
      triangle_count_ += fresh.triangleCount();
      chunks_.emplace(key, std::move(fresh));
      fresh = TriangleMesh();
    } else {
      if (sameMesh(it->second, fresh)) continue;
      triangle_count_ -= it->second.triangleCount();
      if (fresh.indices.empty()) {
        chunks_.erase(it);
      } else {
        triangle_count_ += fresh.triangleCount();
        std::swap(it->second, fresh);
      }
    }
    changed_.push_back(key);
  }
  dirty_list_.clear();
  std::sort(changed_.begin(), changed_.end());
  changed_.erase(std::unique(changed_.begin(), changed_.end()), changed_.end());
  stats_.chunks_changed = int(changed_.size());
}

// Copy vertices [first - 1, first + C + 1] (clamped to the grid, so that the gradient stencil
// becomes one-sided at the grid boundary) into values_, x fastest, reading whole runs of each
// block's dense storage.
void ChunkedMesher::gather(const SparseGrid& grid, const Vec3i& first) {
  const int n = chunk_cells_ + 3;
  const float air = float(grid.dx());
  Vec3i g_lo, g_hi, b0, nb;  // clamped vertex range, its blocks
  for (int a = 0; a < 3; ++a) {
    g_lo[a] = std::max(first[a] - 1, 0);
    g_hi[a] = std::min(first[a] + chunk_cells_ + 1, dims_[a] - 1);
    b0[a] = g_lo[a] / kB;
    nb[a] = g_hi[a] / kB - b0[a] + 1;
  }
  // Block table of the range: dense pointer, or nullptr and the uniform value.
  block_ptr_.resize(size_t(nb.prod()));
  block_value_.resize(size_t(nb.prod()));
  for (int k = 0, t = 0; k < nb.z(); ++k)
    for (int j = 0; j < nb.y(); ++j)
      for (int i = 0; i < nb.x(); ++i, ++t) {
        block_ptr_[t] = grid.blockData(b0.x() + i, b0.y() + j, b0.z() + k);
        block_value_[t] = grid.blockState(b0.x() + i, b0.y() + j, b0.z() + k) == SparseGrid::BlockState::Soil ? -air : air;
      }
  const int x0 = first.x() - 1;  // global x of row[0]
  const int a = g_lo.x(), b = g_hi.x();
  for (int lk = 0; lk < n; ++lk) {
    const int gk = std::clamp(first.z() - 1 + lk, 0, dims_.z() - 1);
    for (int lj = 0; lj < n; ++lj) {
      const int gj = std::clamp(first.y() - 1 + lj, 0, dims_.y() - 1);
      float* row = values_.data() + (size_t(lk) * n + lj) * n;  // row[gi - x0]
      const int offset = ((gk % kB) * kB + (gj % kB)) * kB;
      const int trow = ((gk / kB - b0.z()) * nb.y() + (gj / kB - b0.y())) * nb.x() - b0.x();
      for (int gi = a; gi <= b;) {
        const int bi = gi / kB;
        const int end = std::min(b, bi * kB + kB - 1);
        if (const float* data = block_ptr_[trow + bi]) {
          std::copy(data + offset + gi % kB, data + offset + end % kB + 1, row + (gi - x0));
        } else {
          std::fill(row + (gi - x0), row + (end - x0 + 1), block_value_[trow + bi]);
        }
        gi = end + 1;
      }
      for (int gi = x0; gi < a; ++gi) row[gi - x0] = row[a - x0];
      for (int gi = b + 1; gi < x0 + n; ++gi) row[gi - x0] = row[b - x0];
    }
  }
}

// True when all cells of the chunk lie in uniform blocks of one state: no surface to mesh.
bool ChunkedMesher::uniformChunk(const SparseGrid& grid, const Vec3i& first,
                                 const Vec3i& cells) const {
  int state = -1;
  const Vec3i b0 = first / kB, b1 = (first + cells) / kB;
  for (int bk = b0.z(); bk <= b1.z(); ++bk)
    for (int bj = b0.y(); bj <= b1.y(); ++bj)
      for (int bi = b0.x(); bi <= b1.x(); ++bi) {
        const auto s = grid.blockState(bi, bj, bk);
        if (s == SparseGrid::BlockState::Dense || (state >= 0 && int(s) != state)) return false;
        state = int(s);
      }
  return true;
}

// The surface vertex on the grid edge from local vertex (vi, vj, vk) along `axis`, appended
// to `out`: linear interpolation of the zero crossing, normal from the interpolated central
// differences of values_ (one-sided at the grid boundary).
uint32_t ChunkedMesher::edgeVertex(const Vec3i& first, int axis, int vi, int vj, int vk,
                                   TriangleMesh& out) const {
  const int n = chunk_cells_ + 3;
  const int stride[3] = {1, n, n * n};
  const float* L = values_.data();
  // Gradient scale per axis and local vertex: central differences span two cells, the
  // one-sided ones at the grid boundary one cell.
  auto scale = [&](int a, int g) { return (g == 0 || g == dims_[a] - 1) ? 1.0 : 0.5; };

  const int l0 = ((vk + 1) * n + (vj + 1)) * n + (vi + 1);
  const int l1 = l0 + stride[axis];
  const float v0 = L[l0], v1 = L[l1];
  const double t = double(v0 / (v0 - v1));  // same expression as polygonizeCell()
  const Vec3i g0 = first + Vec3i(vi, vj, vk);
  Vec3i g1 = g0;
  ++g1[axis];
  Eigen::Vector3f p;
  Vec3 normal;
  for (int a = 0; a < 3; ++a) {
    p[a] = float((origin_[a] - position_origin_[a]) + dx_ * (double(g0[a]) + (a == axis ? t : 0.0)));
    const double d0 = double(L[l0 + stride[a]] - L[l0 - stride[a]]) * scale(a, g0[a]);
    const double d1 = double(L[l1 + stride[a]] - L[l1 - stride[a]]) * scale(a, g1[a]);
    normal[a] = (1.0 - t) * d0 + t * d1;
  }
  const double len = normal.norm();
  if (len > 0.0 && std::isfinite(len)) {
    normal /= len;
  } else {
    // Flat stencil (possible in the clamped band): fall back to the edge direction, soil to air.
    normal = Vec3::Zero();
    normal[axis] = v0 < 0.0f ? 1.0 : -1.0;
  }
  out.positions.push_back(p);
  out.normals.push_back(normal.cast<float>());
  return uint32_t(out.positions.size() - 1);
}

// Corner signs, one byte per vertex of the chunk's cells (x fastest, m = C + 1 per axis).
void ChunkedMesher::gatherSigns() {
  const int n = chunk_cells_ + 3;
  const int m = chunk_cells_ + 1;
  const float* L = values_.data();
  signs_.resize(size_t(m) * m * m);
  for (int k = 0, v = 0; k < m; ++k)
    for (int j = 0; j < m; ++j) {
      const float* src = L + ((k + 1) * n + (j + 1)) * n + 1;
      for (int i = 0; i < m; ++i, ++v) signs_[v] = uint8_t(src[i] < 0.0f);
    }
}

// Marching cubes over the chunk's cells from signs_, sharing one vertex per grid edge.
void ChunkedMesher::polygonize(const Vec3i& first, const Vec3i& cells, TriangleMesh& out) {
  const int m = chunk_cells_ + 1;
  const size_t m3 = size_t(m) * m * m;
  const uint8_t* S = signs_.data();
  for (int ck = 0; ck < cells.z(); ++ck) {
    for (int cj = 0; cj < cells.y(); ++cj) {
      // Per vertex column i of this row of cells, the signs of its four vertices in the
      // corner-bit positions of an x = 0 corner (bits 0, 2, 4, 6); a cell's mask is then
      // q[ci] | q[ci + 1] << 1. Rows without a sign change are skipped whole.
      const uint8_t* s00 = S + (size_t(ck) * m + cj) * m;
      const uint8_t* s10 = s00 + m;          // y + 1
      const uint8_t* s01 = s00 + m * m;      // z + 1
      const uint8_t* s11 = s01 + m;          // y + 1, z + 1
      uint8_t q[65];
      uint8_t any = 0, all = 0x55;
      for (int i = 0; i <= cells.x(); ++i) {
        q[i] = uint8_t(s00[i] | (s10[i] << 2) | (s01[i] << 4) | (s11[i] << 6));
        any |= q[i];
        all &= q[i];
      }
      if (any == 0 || all == 0x55) continue;
      for (int ci = 0; ci < cells.x(); ++ci) {
        const int mask = q[ci] | (q[ci + 1] << 1);
        if (mask == 0 || mask == 255) continue;
        uint32_t ids[12];
        const uint16_t edges = detail::kMcEdgeMask[mask];
        for (int e = 0; e < 12; ++e) {
          if (!((edges >> e) & 1)) continue;
          const int c0 = detail::kMcEdgeCorners[e][0];
          const int axis = e / 4;
          const int vi = ci + (c0 & 1), vj = cj + ((c0 >> 1) & 1), vk = ck + ((c0 >> 2) & 1);
          const size_t s = axis * m3 + (size_t(vk) * m + vj) * m + vi;
          uint32_t& slot = edge_vertex_[s];
          if (slot == ~0u) {
            slot = edgeVertex(first, axis, vi, vj, vk, out);
            used_edges_.push_back(uint32_t(s));
          }
          ids[e] = slot;
        }
        const auto& tri = detail::kMcTriangles[mask];
        for (int i = 0; i < 15 && tri[i] >= 0; ++i) out.indices.push_back(ids[tri[i]]);
      }
    }
  }
  // Leave the edge table all-empty for the next chunk (cheaper than clearing it whole).
  for (const uint32_t s : used_edges_) edge_vertex_[s] = ~0u;
  used_edges_.clear();
}

bool ChunkedMesher::meshChunk(const SparseGrid& grid, const ChunkKey& key, TriangleMesh& out) {
  const int C = chunk_cells_;
  const Vec3i first(C * key.x, C * key.y, C * key.z);  // first vertex of the chunk's cells
  Vec3i cells;
  for (int a = 0; a < 3; ++a) cells[a] = std::min(C, dims_[a] - 1 - first[a]);
  if (uniformChunk(grid, first, cells)) return false;
  gather(grid, first);
  gatherSigns();
  polygonize(first, cells, out);
  stats_.cells_visited += int64_t(cells.x()) * cells.y() * cells.z();
  return true;
}

}  // namespace terracut
