#include "levelset/volume.h"

#include <algorithm>

namespace terracut {

// Sum of vertexVolume (Eq. 4 or the centred cell fraction) over every vertex inside the
// grid. A uniform soil block holds -dx at each vertex, i.e. one full cell dx^3 for both
// estimators; uniform air contributes nothing. Blocks on the grid's far faces are partial:
// only their vertices with index < dims count (the rest of their storage is padding).
// Per-block partial sums keep the accumulation order fixed and the round-off small.
double totalVolume(const SparseGrid& grid, VolumeEstimator e) {
  constexpr int B = SparseGrid::kBlock;
  const Vec3i& dims = grid.dims();
  const Vec3i& bd = grid.blockDims();
  const double dx = grid.dx();
  double total = 0.0;
  for (int bk = 0; bk < bd.z(); ++bk) {
    const int nk = std::min(B, dims.z() - bk * B);
    for (int bj = 0; bj < bd.y(); ++bj) {
      const int nj = std::min(B, dims.y() - bj * B);
      for (int bi = 0; bi < bd.x(); ++bi) {
        const int ni = std::min(B, dims.x() - bi * B);
        const SparseGrid::BlockState s = grid.blockState(bi, bj, bk);
        if (s == SparseGrid::BlockState::Air) continue;
        if (s == SparseGrid::BlockState::Soil) {
          // The value get() returns there (-dx as float), so that compact() and densifying
          // never change the total.
          total += double(ni) * nj * nk * vertexVolume(double(-float(dx)), dx, e);
          continue;
        }
        const float* d = grid.blockData(bi, bj, bk);
        double block = 0.0;
        for (int k = 0; k < nk; ++k)
          for (int j = 0; j < nj; ++j)
            for (int i = 0; i < ni; ++i) block += vertexVolume(d[(k * B + j) * B + i], dx, e);
        total += block;
      }
    }
  }
  return total;
}

}  // namespace terracut
