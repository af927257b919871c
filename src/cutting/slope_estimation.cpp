#include "cutting/slope_estimation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "mesh/marching_cubes.h"

namespace terracut {

void LineAccumulator::add(const Vec2& p, const Vec2& normal, double weight) {
  w += weight;
  wx += weight * p.x();
  wy += weight * p.y();
  wxx += weight * p.x() * p.x();
  wxy += weight * p.x() * p.y();
  wyy += weight * p.y() * p.y();
  wn += weight * normal;
  if (weight > best_weight) {
    best_weight = weight;
    best = p;
  }
  ++count;
}

// Weighted total least squares: the line through the weighted centroid along the principal
// axis of the weighted covariance, theta = atan2(2 Cxy, Cxx - Cyy) / 2 (closed form of the 2x2
// eigenproblem). Unlike a y(x) regression it fits a vertical face as well as a flat one.
SlopeLine fitSlopeLine(const LineAccumulator& acc) {
  SlopeLine line;
  line.samples = acc.count;
  if (acc.count == 0 || !(acc.w > 0.0)) return line;
  line.weight_sum = acc.w;
  line.nearest = acc.best;
  line.point = Vec2(acc.wx / acc.w, acc.wy / acc.w);
  Vec2 e = Vec2::UnitX();  // one sample: horizontal line through it (documented)
  if (acc.count >= 2) {
    const double cxx = acc.wxx / acc.w - line.point.x() * line.point.x();
    const double cxy = acc.wxy / acc.w - line.point.x() * line.point.y();
    const double cyy = acc.wyy / acc.w - line.point.y() * line.point.y();
    const double theta = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
    e = Vec2(std::cos(theta), std::sin(theta));
    // Orient: the up normal (-e.y, e.x) towards the air, i.e. along the samples' gradients;
    // without a usable gradient, e points into +h (the up normal then has u >= 0).
    const Vec2 n_up(-e.y(), e.x());
    const double agree = acc.wn.dot(n_up);
    if (std::abs(agree) > 1e-9 * acc.w) {
      if (agree < 0.0) e = -e;
    } else if (e.x() < 0.0) {
      e = -e;
    }
  }
  line.direction = e;
  line.alpha = std::atan2(e.y(), e.x());
  return line;
}

SliceGeometry intersectToolLine(const SlopeLine& line, const Vec2& tool_point, const Vec2& tool_up,
                                double tip_t, double top_t, double dx, const SlopeOptions& options) {
  SliceGeometry g;
  if (line.samples == 0) return g;
  const Vec2 n_raw(-line.direction.y(), line.direction.x());
  const double sin_raw = tool_up.dot(n_raw);  // sine of the angle from the tool ray to L
  double t_x;
  if (std::abs(sin_raw) < std::sin(options.parallel_min)) {
    // No usable intersection: the level of the sample nearest to the tool.
    t_x = tool_up.dot(line.nearest - tool_point);
    g.parallel = true;
  } else {
    t_x = n_raw.dot(line.point - tool_point) / sin_raw;
  }
  g.alpha_raw = line.alpha;
  g.alpha = std::clamp(line.alpha, -options.alpha_max, options.alpha_max);
  g.clamped = g.alpha != line.alpha;
  g.slope_dir = Vec2(std::cos(g.alpha), std::sin(g.alpha));
  const Vec2 n_l(-g.slope_dir.y(), g.slope_dir.x());
  g.intersection = tool_point + t_x * tool_up;
  g.tip = tool_point + tip_t * tool_up;
  g.submerged_length = t_x - tip_t;
  // rho: angle at the intersection between the ray to the tip (-b) and L (into +h).
  g.rho = std::acos(std::clamp(-tool_up.dot(g.slope_dir), -1.0, 1.0));
  const double sin_rho = tool_up.dot(n_l);  // = sin(rho) when the tool rises out of the soil
  g.depth = g.submerged_length * sin_rho;
  // rho strictly inside (0, pi): a clamped L may end up parallel to the tool line.
  g.active = g.submerged_length > 0.0 && sin_rho > 1e-9 && g.depth > 0.0 && g.rho > 1e-9 &&
             g.rho < std::numbers::pi - 1e-9;
  if (!g.active) {
    g.depth = std::max(0.0, g.depth);
    g.submerged_length = std::max(0.0, g.submerged_length);
  }
  // A buried top (the highest P_t more than two cells below L, measured perpendicular to L:
  // the vertices next to the surface have f ~ 0 and need not lose volume, so P_t stops up to
  // about a cell short of L): the tool in soil ends at its top.
  const double top = ((t_x - top_t) * std::max(0.0, sin_rho) > 2.0 * dx) ? top_t : t_x;
  g.contact_length = std::max(0.0, top - tip_t);
  g.contact_top = tool_point + std::max(top, tip_t) * tool_up;
  return g;
}

double gridValueTrilinear(const SparseGrid& grid, const Vec3& p) {
  const Vec3 g = (p - grid.origin()) / grid.dx();
  const Vec3 f0(std::floor(g.x()), std::floor(g.y()), std::floor(g.z()));
  const Vec3 t = g - f0;
  const int i = int(f0.x()), j = int(f0.y()), k = int(f0.z());
  double v = 0.0;
  for (int q = 0; q < 8; ++q) {
    const int a = q & 1, b = (q >> 1) & 1, c = (q >> 2) & 1;
    const double w = (a ? t.x() : 1.0 - t.x()) * (b ? t.y() : 1.0 - t.y()) * (c ? t.z() : 1.0 - t.z());
    v += w * grid.get(i + a, j + b, k + c);
  }
  return v;
}

bool probeSurfaceAbove(const SparseGrid& grid, const Vec3& from, const Vec3& up, double max_distance,
                       Vec3* hit) {
  const double step = 0.5 * grid.dx();
  double prev = gridValueTrilinear(grid, from);
  if (!(prev < 0.0)) return false;
  for (double t = step; t <= max_distance + 1e-12; t += step) {
    const double v = gridValueTrilinear(grid, from + t * up);
    if (v >= 0.0) {
      const double s = prev / (prev - v);  // in [0, 1]
      *hit = from + (t - step + s * step) * up;
      return true;
    }
    prev = v;
  }
  return false;
}

void SlopeEstimator::begin(const SparseGrid& grid, const SlicingFrame& frame, const SlopeOptions& options) {
  grid_ = &grid;
  frame_ = &frame;
  options_ = options;
  const double dx = grid.dx();
  half_window_ = 0.5 * frame.slice_width + 0.5 * dx;
  march_margin_ = 0.5 * dx * frame.plane_normal.lpNorm<1>();
  sample_margin_ = march_margin_ + dx;
  if (keys_.empty()) {
    keys_.assign(4096, -1);
    slots_.assign(4096, 0);
  } else {
    std::fill(keys_.begin(), keys_.end(), int64_t(-1));
  }
  mask_ = keys_.size() - 1;
  cells_.clear();
  samples_.clear();
  seeds_.clear();
  queue_.clear();
  visit_counter_ = 0;
}

bool SlopeEstimator::inWindow(int index, double s) const {
  return std::abs(s - frame_->midS(index)) < half_window_;
}

int SlopeEstimator::cellId(int i, int j, int k) {
  const Vec3i& d = grid_->dims();
  // Cells with a corner outside the grid are valid (outside reads as air) up to one layer.
  if (i < -1 || j < -1 || k < -1 || i >= d.x() || j >= d.y() || k >= d.z()) return -1;
  const int64_t key = (int64_t(k + 1) * (d.y() + 1) + (j + 1)) * int64_t(d.x() + 1) + (i + 1);
  size_t h = size_t((uint64_t(key) * 0x9E3779B97F4A7C15ull) >> 20) & mask_;
  while (keys_[h] != -1) {
    if (keys_[h] == key) return slots_[h];
    h = (h + 1) & mask_;
  }
  keys_[h] = key;
  slots_[h] = int32_t(cells_.size());

  Cell c;
  c.corner = Vec3i(i, j, k);
  std::array<float, 8> v;
  for (int q = 0; q < 8; ++q) v[q] = grid_->get(i + (q & 1), j + ((q >> 1) & 1), k + ((q >> 2) & 1));
  const int mask = cellMask(v);
  c.surface = mask != 0 && mask != 255;
  if (c.surface) {
    const Vec3 centre = grid_->position(i, j, k) + Vec3::Constant(0.5 * grid_->dx());
    c.s = frame_->sCoordinate(centre);
    c.distance = frame_->planeDistance(centre);
    // Cells with a corner outside the grid are not marched: outside reads as air, so the
    // grid's side faces would look like vertical soil faces.
    const bool interior = i >= 0 && j >= 0 && k >= 0 && i + 1 < d.x() && j + 1 < d.y() && k + 1 < d.z();
    c.marchable = interior && c.distance > -march_margin_ && c.distance <= options_.march;
    c.sampleable = c.marchable && c.distance > sample_margin_;
    // Edge (axis a, offsets o1 along a+1, o2 along a+2): corners with bit a = 0 and 1.
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, e = (a + 2) % 3;
      for (int o = 0; o < 4; ++o) {
        const int c0 = ((o & 1) << b) | (((o >> 1) & 1) << e);
        const int c1 = c0 | (1 << a);
        if ((v[c0] < 0.0f) != (v[c1] < 0.0f)) c.edges |= uint16_t(1u << (a * 4 + o));
      }
    }
  }
  cells_.push_back(c);
  if (2 * cells_.size() > keys_.size()) grow();
  return int(cells_.size()) - 1;
}

void SlopeEstimator::grow() {
  const size_t capacity = keys_.size() * 2;
  keys_.assign(capacity, -1);
  slots_.assign(capacity, 0);
  mask_ = capacity - 1;
  const Vec3i& d = grid_->dims();
  for (size_t id = 0; id < cells_.size(); ++id) {
    const Vec3i& q = cells_[id].corner;
    const int64_t key = (int64_t(q.z() + 1) * (d.y() + 1) + (q.y() + 1)) * int64_t(d.x() + 1) + (q.x() + 1);
    size_t h = size_t((uint64_t(key) * 0x9E3779B97F4A7C15ull) >> 20) & mask_;
    while (keys_[h] != -1) h = (h + 1) & mask_;
    keys_[h] = key;
    slots_[h] = int32_t(id);
  }
}

int SlopeEstimator::sampleOf(int cell_id) {
  Cell& c = cells_[size_t(cell_id)];
  if (c.sample >= 0) return c.sample;
  const Vec3i& q = c.corner;
  std::array<float, 8> v;
  for (int m = 0; m < 8; ++m) v[m] = grid_->get(q.x() + (m & 1), q.y() + ((m >> 1) & 1), q.z() + ((m >> 2) & 1));
  const double dx = grid_->dx();
  std::array<std::array<Vec3, 3>, 5> tris;
  const int n = polygonizeCell(v, grid_->position(q.x(), q.y(), q.z()), dx, tris);
  SurfaceSample s;
  Vec3 sum = Vec3::Zero();
  for (int t = 0; t < n; ++t) sum += (tris[t][0] + tris[t][1] + tris[t][2]) / 3.0;
  s.position = n > 0 ? Vec3(sum / n) : Vec3(grid_->position(q.x(), q.y(), q.z()) + Vec3::Constant(0.5 * dx));
  // Trilinear gradient at the centre: the mean of the four corner differences per axis.
  Vec3 grad = Vec3::Zero();
  for (int m = 0; m < 8; ++m) {
    for (int a = 0; a < 3; ++a) grad[a] += ((m >> a) & 1 ? 1.0 : -1.0) * v[m];
  }
  const double gn = grad.norm();
  s.normal = gn > 0.0 ? Vec3(grad / gn) : Vec3(Vec3::Zero());
  s.distance = frame_->planeDistance(s.position);
  samples_.push_back(s);
  c.sample = int(samples_.size()) - 1;
  return c.sample;
}

void SlopeEstimator::seed(const std::vector<RemovedSample>& removed) {
  std::vector<char>& is_seed = is_seed_;
  is_seed.clear();
  for (const RemovedSample& r : removed) {
    for (int q = 0; q < 8; ++q) {
      const int id = cellId(r.vertex.x() - 1 + (q & 1), r.vertex.y() - 1 + ((q >> 1) & 1),
                            r.vertex.z() - 1 + ((q >> 2) & 1));
      if (id < 0 || !cells_[size_t(id)].marchable) continue;
      if (is_seed.size() < cells_.size()) is_seed.resize(cells_.size(), 0);
      if (is_seed[size_t(id)]) continue;
      is_seed[size_t(id)] = 1;
      seeds_.push_back(id);
    }
  }
}

SlopeLine SlopeEstimator::estimate(int index, std::vector<int>* sample_ids) {
  const int visit = visit_counter_++;
  queue_.clear();
  for (int id : seeds_) {
    Cell& c = cells_[size_t(id)];
    if (c.visit == visit || !inWindow(index, c.s)) continue;
    c.visit = visit;
    queue_.push_back(id);
  }
  LineAccumulator acc;
  const Vec3 mid = frame_->midOrigin(index);
  for (size_t head = 0; head < queue_.size(); ++head) {
    const int id = queue_[head];
    if (cells_[size_t(id)].sampleable) {
      const int sid = sampleOf(id);
      const SurfaceSample& s = samples_[size_t(sid)];
      const Vec3 r = s.position - mid;
      const double weight = std::exp(-std::max(0.0, s.distance) / options_.decay);
      acc.add(Vec2(r.dot(frame_->h_axis), r.dot(frame_->up)),
              Vec2(s.normal.dot(frame_->h_axis), s.normal.dot(frame_->up)), weight);
      if (sample_ids) sample_ids->push_back(sid);
    }
    // Neighbours across every sign-changing edge: the 3 other cells sharing it.
    const Vec3i q = cells_[size_t(id)].corner;
    const uint16_t edges = cells_[size_t(id)].edges;
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, e = (a + 2) % 3;
      for (int o = 0; o < 4; ++o) {
        if (!((edges >> (a * 4 + o)) & 1)) continue;
        const int o1 = o & 1, o2 = (o >> 1) & 1;
        for (int p = 0; p < 4; ++p) {
          const int db = o1 - 1 + (p & 1), de = o2 - 1 + ((p >> 1) & 1);
          if (db == 0 && de == 0) continue;
          Vec3i n = q;
          n[b] += db;
          n[e] += de;
          const int nid = cellId(n.x(), n.y(), n.z());
          if (nid < 0) continue;
          Cell& nc = cells_[size_t(nid)];  // cellId may grow cells_: take the reference after
          if (nc.visit == visit || !nc.marchable || !inWindow(index, nc.s)) continue;
          nc.visit = visit;
          queue_.push_back(nid);
        }
      }
    }
  }
  return fitSlopeLine(acc);
}

}  // namespace terracut
