#include "particles/surcharge.h"

#include <cmath>

#include "core/error.h"

namespace terracut {

double footprintDistance(const SliceRecord& slice, const Vec3& point, double slice_width,
                         const Vec3& up) {
  if (!slice.active) return -1.0;
  auto plan = [&](const Vec3& v) { return Vec3(v - up * up.dot(v)); };
  const Vec3 seg = plan(slice.line_b - slice.line_a);
  const double len = seg.norm();
  // A segment shorter than a micrometre has no footprint worth measuring.
  if (!(len > 1e-6)) return -1.0;
  const Vec3 e = seg / len;
  const Vec3 rel = plan(point - slice.line_a);
  const double t = rel.dot(e);
  if (t < 0.0 || t > len) return -1.0;
  const double lateral = (rel - t * e).norm();
  return lateral <= 0.5 * slice_width ? lateral : -1.0;
}

std::map<int, double> surchargePerSlice(const std::vector<TerrainContact>& contacts,
                                        const std::vector<SliceRecord>& slices,
                                        double slice_width, const Vec3& gravity) {
  const double g = gravity.norm();
  if (!(g > 0.0)) throw Error("surchargePerSlice: gravity must be non-zero");
  if (!(slice_width > 0.0))
    throw Error("surchargePerSlice: slice_width must be > 0, got " + std::to_string(slice_width));
  const Vec3 down = gravity / g;
  const Vec3 up = -down;
  std::map<int, double> q;
  for (const SliceRecord& s : slices)
    if (s.active) q[s.index] = 0.0;
  for (const TerrainContact& c : contacts) {
    int best = -1;
    double best_d = 0.0;
    for (size_t n = 0; n < slices.size(); ++n) {
      const double d = footprintDistance(slices[n], c.point, slice_width, up);
      if (d < 0.0) continue;
      if (best < 0 || d < best_d || (d == best_d && slices[n].index < slices[best].index)) {
        best = int(n);
        best_d = d;
      }
    }
    if (best >= 0) q[slices[best].index] += c.force.dot(down) / slice_width;
  }
  return q;
}

std::map<int, double> removedVolumePerSlice(const CarveResult& carve, const Vec3& tool_origin,
                                            const Vec3& width_axis, double slice_width) {
  if (!(slice_width > 0.0))
    throw Error("removedVolumePerSlice: slice_width must be > 0, got " + std::to_string(slice_width));
  std::map<int, double> v;
  for (const RemovedSample& r : carve.removed) {
    const double s = (r.tool_point - tool_origin).dot(width_axis);
    v[int(std::floor(s / slice_width))] += r.volume;
  }
  return v;
}

std::map<int, double> removedVolumePerSlice(const CarveResult& carve, const Vec3& tool_origin,
                                            const std::vector<SliceRecord>& slices,
                                            const Vec3& fallback_width_axis, double slice_width) {
  Vec3 w = fallback_width_axis;
  if (!slices.empty()) {
    const Vec3 c = slices.front().u_axis.cross(slices.front().h_axis);
    if (c.norm() > 0.5) w = c.normalized();
  }
  return removedVolumePerSlice(carve, tool_origin, w, slice_width);
}

}  // namespace terracut
