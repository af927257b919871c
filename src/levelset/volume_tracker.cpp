#include "levelset/volume_tracker.h"

#include <algorithm>

namespace terracut {

VolumeTracker::VolumeTracker(const SparseGrid& grid, VolumeEstimator estimator) : estimator_(estimator) {
  const Vec3i bd = grid.blockDims();
  const size_t nb = size_t(bd.x()) * bd.y() * bd.z();
  block_volume_.assign(nb, 0.0);
  block_version_.assign(nb, 0u);
  block_state_.assign(nb, 255u);  // forces the first update to sum every block
  update(grid);
}

double VolumeTracker::blockVolume(const SparseGrid& grid, int bi, int bj, int bk) const {
  constexpr int B = SparseGrid::kBlock;
  const Vec3i d = grid.dims();
  const int ni = std::min(B, d.x() - bi * B), nj = std::min(B, d.y() - bj * B), nk = std::min(B, d.z() - bk * B);
  const double dx = grid.dx();
  const auto state = grid.blockState(bi, bj, bk);
  if (state == SparseGrid::BlockState::Air) return 0.0;
  // A uniform soil block holds the value get() reads there, -dx as a float (as totalVolume
  // counts it): with Eq. 4's fraction -f / dx a float(dx) below dx (dx = 0.08 m, say) holds a
  // little under dx^3, so counting dx^3 lost 2.2e-8 of a block's volume whenever a block
  // turned dense, which the removed volume does not hold (the budget's error reached 1.9e-9).
  if (state == SparseGrid::BlockState::Soil)
    return double(ni) * nj * nk * vertexVolume(double(-float(dx)), dx, estimator_);
  const float* v = grid.blockData(bi, bj, bk);
  double sum = 0.0;
  for (int k = 0; k < nk; ++k)
    for (int j = 0; j < nj; ++j)
      for (int i = 0; i < ni; ++i) sum += vertexVolume(v[(k * B + j) * B + i], dx, estimator_);
  return sum;
}

double VolumeTracker::update(const SparseGrid& grid) {
  if (grid.version() == seen_version_) return double(total_);
  seen_version_ = grid.version();
  const Vec3i bd = grid.blockDims();
  auto refresh = [&](size_t b, int bi, int bj, int bk) {
    const uint32_t ver = grid.blockVersion(bi, bj, bk);
    const uint8_t st = uint8_t(grid.blockState(bi, bj, bk));
    if (ver == block_version_[b] && st == block_state_[b]) return;
    block_version_[b] = ver;
    block_state_[b] = st;
    const double v = blockVolume(grid, bi, bj, bk);
    // Incremental, in increasing block order: deterministic for a given history.
    total_ += static_cast<long double>(v) - block_volume_[b];
    block_volume_[b] = v;
  };
  if (cursor_valid_ && grid.changedBlocksSince(cursor_, changed_)) {
    for (const int32_t id : changed_) {
      const int bi = id % bd.x(), bj = (id / bd.x()) % bd.y(), bk = id / (bd.x() * bd.y());
      refresh(size_t(id), bi, bj, bk);
    }
  } else {
    size_t b = 0;
    for (int bk = 0; bk < bd.z(); ++bk)
      for (int bj = 0; bj < bd.y(); ++bj)
        for (int bi = 0; bi < bd.x(); ++bi, ++b) refresh(b, bi, bj, bk);
  }
  cursor_ = grid.changeCursor();
  cursor_valid_ = true;
  return double(total_);
}

}  // namespace terracut
