#include "particles/surcharge.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace terracut {

FootprintFrame footprintFrame(const SliceRecord& slice, double slice_width, const Vec3& up) {
  FootprintFrame f;
  if (!slice.active) return f;
  auto plan = [&](const Vec3& v) { return Vec3(v - up * up.dot(v)); };
  const Vec3 seg = plan(slice.line_b - slice.line_a);
  const double len = seg.norm();
  // A segment shorter than a micrometre has no footprint worth measuring.
  if (!(len > 1e-6)) return f;
  f.origin = slice.line_a;
  f.along = seg / len;
  f.across = up.cross(f.along);
  const double w = slice.width > 0.0 ? slice.width : slice_width;
  const double c = slice.width > 0.0 ? slice.strip_offset : 0.0;
  f.lo = c - 0.5 * w;
  f.hi = c + 0.5 * w;
  f.width = w;
  f.valid = true;
  return f;
}

namespace {
/// (t along L, lateral offset) of a point in a footprint frame [m], plan view.
Vec2 footprintCoords(const FootprintFrame& f, const Vec3& point, const Vec3& up) {
  Vec3 rel = point - f.origin;
  rel -= up * up.dot(rel);
  return Vec2(rel.dot(f.along), rel.dot(f.across));
}

/// The slice (position in `frames`) whose strip holds `point` with t in [0, reach]: the
/// nearest strip centre, the lower index on a tie; -1 for none.
int owningSlice(const std::vector<FootprintFrame>& frames, const std::vector<SliceRecord>& slices,
                const Vec3& point, const Vec3& up, double reach, double* t_out) {
  int best = -1;
  double best_d = 0.0;
  for (size_t n = 0; n < frames.size(); ++n) {
    const FootprintFrame& f = frames[n];
    if (!f.valid) continue;
    const Vec2 tc = footprintCoords(f, point, up);
    if (tc.x() < 0.0 || tc.x() > reach || tc.y() < f.lo || tc.y() > f.hi) continue;
    const double d = std::abs(tc.y() - 0.5 * (f.lo + f.hi));
    if (best < 0 || d < best_d || (d == best_d && slices[n].index < slices[size_t(best)].index)) {
      best = int(n);
      best_d = d;
      *t_out = tc.x();
    }
  }
  return best;
}

std::vector<FootprintFrame> frames(const std::vector<SliceRecord>& slices, double slice_width,
                                   const Vec3& up) {
  std::vector<FootprintFrame> out;
  out.reserve(slices.size());
  for (const SliceRecord& s : slices) out.push_back(footprintFrame(s, slice_width, up));
  return out;
}

Vec3 downOf(const Vec3& gravity, const char* who) {
  const double g = gravity.norm();
  if (!(g > 0.0)) throw Error(std::string(who) + ": gravity must be non-zero");
  return gravity / g;
}
}  // namespace

double footprintDistance(const SliceRecord& slice, const Vec3& point, double slice_width,
                         const Vec3& up) {
  const FootprintFrame f = footprintFrame(slice, slice_width, up);
  if (!f.valid) return -1.0;
  const Vec3 seg = slice.line_b - slice.line_a;
  const double len = (seg - up * up.dot(seg)).norm();
  const Vec2 tc = footprintCoords(f, point, up);
  if (tc.x() < 0.0 || tc.x() > len || tc.y() < f.lo || tc.y() > f.hi) return -1.0;
  return std::abs(tc.y() - 0.5 * (f.lo + f.hi));
}

std::map<int, double> surchargePerSlice(const std::vector<TerrainContact>& contacts,
                                        const std::vector<SliceRecord>& slices,
                                        double slice_width, const Vec3& gravity) {
  const Vec3 down = downOf(gravity, "surchargePerSlice");
  if (!(slice_width > 0.0))
    throw Error("surchargePerSlice: slice_width must be > 0, got " + std::to_string(slice_width));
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
    if (best >= 0) {
      const SliceRecord& s = slices[size_t(best)];
      q[s.index] += c.force.dot(down) / (s.width > 0.0 ? s.width : slice_width);
    }
  }
  return q;
}

std::map<int, SurchargeProfile> surchargeProfiles(const std::vector<TerrainContact>& contacts,
                                                  const std::vector<SliceRecord>& slices,
                                                  double slice_width, const Vec3& gravity,
                                                  double reach, double bin) {
  const Vec3 down = downOf(gravity, "surchargeProfiles");
  if (!(slice_width > 0.0) || !(bin > 0.0) || !(reach > 0.0))
    throw Error("surchargeProfiles: slice_width, bin and reach must be > 0");
  const Vec3 up = -down;
  const std::vector<FootprintFrame> fr = frames(slices, slice_width, up);
  const int bins = int(std::ceil(reach / bin));
  std::map<int, std::vector<double>> per_bin;
  for (size_t n = 0; n < slices.size(); ++n)
    if (fr[n].valid) per_bin[slices[n].index].assign(size_t(bins), 0.0);
  for (const TerrainContact& c : contacts) {
    double t = 0.0;
    const int n = owningSlice(fr, slices, c.point, up, reach, &t);
    if (n < 0) continue;
    const int k = std::min(int(t / bin), bins - 1);
    per_bin[slices[size_t(n)].index][size_t(k)] += c.force.dot(down) / fr[size_t(n)].width;
  }
  std::map<int, SurchargeProfile> out;
  for (const auto& [index, loads] : per_bin) {
    SurchargeProfile p;
    p.bin = bin;
    p.cumulative.assign(loads.size() + 1, 0.0);
    for (size_t k = 0; k < loads.size(); ++k) p.cumulative[k + 1] = p.cumulative[k] + loads[k];
    out[index] = std::move(p);
  }
  return out;
}

std::map<int, double> columnWeightPerSlice(const std::vector<Vec3>& centres, double particle_weight,
                                           const std::vector<SliceRecord>& slices,
                                           double slice_width, const Vec3& gravity, double reach) {
  const Vec3 up = -downOf(gravity, "columnWeightPerSlice");
  const std::vector<FootprintFrame> fr = frames(slices, slice_width, up);
  std::map<int, double> w;
  for (size_t n = 0; n < slices.size(); ++n)
    if (fr[n].valid) w[slices[n].index] = 0.0;
  for (const Vec3& c : centres) {
    double t = 0.0;
    const int n = owningSlice(fr, slices, c, up, reach, &t);
    if (n >= 0) w[slices[size_t(n)].index] += particle_weight / fr[size_t(n)].width;
  }
  return w;
}

SurchargeFilter::SurchargeFilter(double tau) : tau_(tau) {
  if (!(tau >= 0.0) || !std::isfinite(tau))
    throw Error("SurchargeFilter: time constant must be finite and >= 0 [s], got " + std::to_string(tau));
}

std::map<int, SurchargeProfile> SurchargeFilter::update(const std::map<int, SurchargeProfile>& raw,
                                                        double dt) {
  const double k = tau_ > 0.0 ? 1.0 - std::exp(-dt / tau_) : 1.0;
  for (auto& [index, f] : state_)
    if (!raw.count(index))
      for (double& x : f) x -= k * x;  // no input this step: decay
  std::map<int, SurchargeProfile> out;
  for (const auto& [index, p] : raw) {
    if (bin_ == 0.0) bin_ = p.bin;
    if (p.bin != bin_) throw Error("SurchargeFilter: profiles with different bins");
    std::vector<double>& f = state_[index];
    const size_t n = p.cumulative.empty() ? 0 : p.cumulative.size() - 1;
    if (f.size() < n) f.resize(n, 0.0);
    SurchargeProfile q;
    q.bin = p.bin;
    q.cumulative.assign(f.size() + 1, 0.0);
    for (size_t b = 0; b < f.size(); ++b) {
      const double x = b < n ? p.cumulative[b + 1] - p.cumulative[b] : 0.0;
      f[b] += k * (x - f[b]);
      q.cumulative[b + 1] = q.cumulative[b] + f[b];
    }
    out[index] = std::move(q);
  }
  return out;
}

void boundBelowByZero(std::map<int, SurchargeProfile>* profiles) {
  for (auto& [index, p] : *profiles) {
    std::vector<double>& c = p.cumulative;
    // Up to the first bin that pulls the profile is kept as it is (bit for bit: a profile
    // without such a bin is not rebuilt); from there each bin adds max(0, its load).
    size_t k = 1;
    while (k < c.size() && !(c[k] < c[k - 1])) ++k;
    double before = k < c.size() ? c[k - 1] : 0.0;  // the old cumulative at bin k's start
    for (; k < c.size(); ++k) {
      const double load = c[k] - before;  // bin k's load [N/m]
      before = c[k];
      c[k] = c[k - 1] + std::max(0.0, load);
    }
  }
}

void boundByColumnWeight(std::map<int, SurchargeProfile>* profiles,
                         const std::map<int, double>& column_weight) {
  for (auto& [index, p] : *profiles) {
    const auto it = column_weight.find(index);
    const double bound = it == column_weight.end() ? 0.0 : it->second;
    const double total = p.total();
    if (total > bound && total > 0.0) {
      const double s = bound / total;
      for (double& c : p.cumulative) c *= s;
    }
  }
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
  if (!slices.empty() && slices.front().widthAxis() != Vec3::Zero()) w = slices.front().widthAxis();
  std::map<int, double> v = removedVolumePerSlice(carve, tool_origin, w, slice_width);
  if (slices.empty()) return v;
  int lo = slices.front().index, hi = lo;
  for (const SliceRecord& s : slices) {
    lo = std::min(lo, s.index);
    hi = std::max(hi, s.index);
  }
  std::map<int, double> inside;
  for (const auto& [index, volume] : v) inside[std::clamp(index, lo, hi)] += volume;
  return inside;
}

}  // namespace terracut
