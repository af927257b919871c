#include "particles/spawn.h"

#include <cmath>

namespace terracut {

std::vector<Vec3> spawnCandidates(const SliceRecord& slice, double radius, double gap,
                                  int layers, const Vec3& up) {
  std::vector<Vec3> out;
  if (!slice.active) return out;
  const Vec3 seg = slice.line_b - slice.line_a;
  const double len = seg.norm();
  if (!(len > 1e-9)) return out;
  const Vec3 e = seg / len;
  // Upward normal of L inside the slicing plane (L lies in that plane, so does u_axis).
  Vec3 n = up - e * e.dot(up);
  if (n.norm() < 1e-9) return out;  // L vertical: no "on top"
  n.normalize();
  // An edge slice's footprint is its clipped strip, strip_offset +- width / 2 about the
  // mid-plane along w = u x h (docs/model.md section 6): its spots sit over that strip's
  // centre. On the mid-plane they lay up to w_s / 2 beside the blade's side (a 1.02 m blade
  // in slices of 0.5 m: 70 of 158 particles spawned outside the grid's +-0.6 m).
  const Vec3 lateral = slice.width > 0.0 ? Vec3(slice.widthAxis() * slice.strip_offset) : Vec3(Vec3::Zero());
  const double reach = std::max(len, 2.0 * radius);
  for (int k = 0; k < layers; ++k) {
    const double height = radius + gap + k * (2.0 * radius + gap);
    for (double t = radius; t <= reach + 1e-12; t += radius) {
      if (out.size() >= kMaxSpawnCandidates) return out;
      out.push_back(slice.line_a + lateral + e * t + n * height);
    }
  }
  return out;
}

double sampleGrid(const SparseGrid& grid, const Vec3& p) {
  const double dx = grid.dx();
  const Vec3 q = (p - grid.origin()) / dx;
  const int i = int(std::floor(q.x())), j = int(std::floor(q.y())), k = int(std::floor(q.z()));
  const double fx = q.x() - i, fy = q.y() - j, fz = q.z() - k;
  double v = 0.0;
  for (int c = 0; c < 8; ++c) {
    const int di = c & 1, dj = (c >> 1) & 1, dk = (c >> 2) & 1;
    const double w = (di ? fx : 1 - fx) * (dj ? fy : 1 - fy) * (dk ? fz : 1 - fz);
    v += w * grid.get(i + di, j + dj, k + dk);
  }
  return v;
}

bool clearOfSoil(const SparseGrid& grid, const Vec3& centre, double radius) {
  if (!(sampleGrid(grid, centre) > 0.0)) return false;
  for (int a = 0; a < 3; ++a)
    for (int s = -1; s <= 1; s += 2) {
      Vec3 p = centre;
      p[a] += s * radius;
      if (!(sampleGrid(grid, p) > 0.0)) return false;
    }
  return true;
}

}  // namespace terracut
