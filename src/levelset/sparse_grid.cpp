#include "levelset/sparse_grid.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace terracut {

SparseGrid::SparseGrid(const Vec3& min, const Vec3& max, double dx) : dx_(dx), fdx_(float(dx)), origin_(min) {
  if (!(dx > 0.0) || !std::isfinite(dx)) throw Error("grid: dx must be positive, got " + std::to_string(dx));
  for (int a = 0; a < 3; ++a) {
    if (!(max[a] > min[a])) throw Error("grid: max must exceed min on every axis");
    const double n = vertexCount(max[a] - min[a], dx);
    if (n > 2.0e6) throw Error("grid: too many vertices along one axis");
    dims_[a] = int(n);
    block_dims_[a] = (dims_[a] + kBlock - 1) / kBlock;
  }
  const size_t nb = size_t(block_dims_.x()) * block_dims_.y() * block_dims_.z();
  if (nb > (size_t(1) << 31)) throw Error("grid: too many blocks (" + std::to_string(nb) + ")");
  block_index_.assign(nb, kAirSlot);
  block_version_.assign(nb, 0u);
}


float SparseGrid::set(int i, int j, int k, float value) {
  if (!inside(i, j, k)) return fdx_;
  value = std::clamp(value, -fdx_, fdx_);
  const int bi = i / kBlock, bj = j / kBlock, bk = k / kBlock;
  const size_t b = blockId(bi, bj, bk);
  int32_t s = block_index_[b];
  const int local = ((k % kBlock) * kBlock + (j % kBlock)) * kBlock + (i % kBlock);
  if (s < 0) {
    const float u = (s == kAirSlot) ? fdx_ : -fdx_;
    if (value == u) return u;
    denseBlock(bi, bj, bk);
    s = block_index_[b];
  }
  float& slot = dense_[size_t(s) * kBlockVolume + local];
  const float old = slot;
  if (old != value) {
    slot = value;
    bump(b);
  }
  return old;
}

void SparseGrid::setBlockUniform(int bi, int bj, int bk, BlockState state) {
  if (state == BlockState::Dense) throw Error("setBlockUniform: state must be Air or Soil");
  const size_t b = blockId(bi, bj, bk);
  const int32_t want = state == BlockState::Air ? kAirSlot : kSoilSlot;
  const int32_t s = block_index_[b];
  if (s == want) return;
  if (s >= 0) free_slots_.push_back(s);
  block_index_[b] = want;
  bump(b);
}

float* SparseGrid::densify(int bi, int bj, int bk) {
  const size_t b = blockId(bi, bj, bk);
  int32_t s = block_index_[b];
  if (s >= 0) return dense_.data() + size_t(s) * kBlockVolume;
  const float u = (s == kAirSlot) ? fdx_ : -fdx_;
  int32_t slot;
  if (!free_slots_.empty()) {
    slot = free_slots_.back();
    free_slots_.pop_back();
  } else {
    slot = int32_t(dense_.size() / kBlockVolume);
    dense_.resize(dense_.size() + kBlockVolume);
  }
  std::fill_n(dense_.data() + size_t(slot) * kBlockVolume, kBlockVolume, u);
  block_index_[b] = slot;
  return dense_.data() + size_t(slot) * kBlockVolume;
}


void SparseGrid::bump(size_t b, uint32_t times) {
  if (times == 0) return;
  block_version_[b] += times;
  version_ += times;
  // Consecutive writes mostly hit the same block: log it once per run of writes, and again
  // after a changeCursor() (a consumer's cursor must find the block after it).
  if (change_log_.empty() || change_log_.back() != int32_t(b) || log_base_ + change_log_.size() <= cursor_mark_) {
    if (change_log_.capacity() < kChangeLogCapacity) change_log_.reserve(kChangeLogCapacity);
    if (change_log_.size() >= kChangeLogCapacity) {
      // Keep the newer half: cursors into it stay valid.
      const size_t drop = change_log_.size() / 2;
      change_log_.erase(change_log_.begin(), change_log_.begin() + std::ptrdiff_t(drop));
      log_base_ += drop;
    }
    change_log_.push_back(int32_t(b));
  }
}

bool SparseGrid::changedBlocksSince(uint64_t cursor, std::vector<int32_t>& out) const {
  out.clear();
  if (cursor < log_base_) return false;
  const size_t first = size_t(cursor - log_base_);
  if (first > change_log_.size()) return false;
  out.assign(change_log_.begin() + std::ptrdiff_t(first), change_log_.end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return true;
}

void SparseGrid::compact() {
  for (size_t b = 0; b < block_index_.size(); ++b) {
    const int32_t s = block_index_[b];
    if (s < 0) continue;
    const float* d = dense_.data() + size_t(s) * kBlockVolume;
    const float first = d[0];
    if (first != fdx_ && first != -fdx_) continue;
    // Only vertices inside the grid count: in partial blocks on the far faces the padding
    // beyond dims is never read through get() (which returns air there) and may hold
    // anything (the densify fill value, or what a bulk writer put there).
    const int bi = int(b % size_t(block_dims_.x()));
    const int bj = int((b / size_t(block_dims_.x())) % size_t(block_dims_.y()));
    const int bk = int(b / (size_t(block_dims_.x()) * block_dims_.y()));
    const int ni = std::min(kBlock, dims_.x() - bi * kBlock);
    const int nj = std::min(kBlock, dims_.y() - bj * kBlock);
    const int nk = std::min(kBlock, dims_.z() - bk * kBlock);
    bool uniform = true;
    for (int k = 0; k < nk && uniform; ++k)
      for (int j = 0; j < nj && uniform; ++j)
        uniform = std::all_of(d + (k * kBlock + j) * kBlock, d + (k * kBlock + j) * kBlock + ni,
                              [&](float v) { return v == first; });
    if (!uniform) continue;
    free_slots_.push_back(s);
    block_index_[b] = first > 0 ? kAirSlot : kSoilSlot;
  }
}

void SparseGrid::reserveDenseBlocks(size_t n) { dense_.reserve(n * kBlockVolume); }

size_t SparseGrid::denseBlockCount() const {
  return dense_.size() / kBlockVolume - free_slots_.size();
}

size_t SparseGrid::memoryBytes() const {
  return block_index_.capacity() * sizeof(int32_t) + block_version_.capacity() * sizeof(uint32_t) +
         dense_.capacity() * sizeof(float) + free_slots_.capacity() * sizeof(int32_t) +
         change_log_.capacity() * sizeof(int32_t);
}

}  // namespace terracut
