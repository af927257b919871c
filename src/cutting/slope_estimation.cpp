#include "cutting/slope_estimation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <emmintrin.h>

#include "core/exp_no_errno.h"
#include "core/int_round.h"
#include "mesh/marching_cubes.h"

namespace terracut {

namespace {
// LineAccumulator::add's body, inlined into the shared march (about 6,800 calls per step for
// the excavator, where a call's register saves cost a fifth of the sum itself).
[[gnu::always_inline]] inline void accumulate(LineAccumulator& a, const Vec2& p, const Vec2& normal, double weight,
                                              double rank) {
  if (rank < 0.0) rank = weight;
  a.w += weight;
  a.wx += weight * p.x();
  a.wy += weight * p.y();
  a.wxx += weight * p.x() * p.x();
  a.wxy += weight * p.x() * p.y();
  a.wyy += weight * p.y() * p.y();
  a.wn += weight * normal;
  if (rank > a.best_weight) {
    a.best_weight = rank;
    a.best = p;
  }
  ++a.count;
}
}  // namespace

void LineAccumulator::add(const Vec2& p, const Vec2& normal, double weight, double rank) {
  accumulate(*this, p, normal, weight, rank);
}

// Weighted total least squares: the line through the weighted centroid along the principal
// axis of the weighted covariance, theta = atan2(2 Cxy, Cxx - Cyy) / 2 (closed form of the 2x2
// eigenproblem). Unlike a y(x) regression it fits a vertical face as well as a flat one.
SlopeLine fitSlopeLine(const LineAccumulator& acc) {
  SlopeLine line;
  // Samples of zero weight (all on the window's edges, where the edge factors vanish) are no
  // line: samples = 0, so that the caller takes its no-line path instead of the default
  // line through the slice's origin.
  if (acc.count == 0 || !(acc.w > 0.0)) return line;
  line.samples = acc.count;
  line.weight_sum = acc.w;
  line.nearest = acc.best;
  line.point = Vec2(acc.wx / acc.w, acc.wy / acc.w);
  Vec2 e = Vec2::UnitX();  // one sample: horizontal line through it (documented)
  const double cxx = acc.wxx / acc.w - line.point.x() * line.point.x();
  const double cxy = acc.wxy / acc.w - line.point.x() * line.point.y();
  const double cyy = acc.wyy / acc.w - line.point.y() * line.point.y();
  // Samples that coincide in (h, u) (a single column of cells across the strip, e.g. the last
  // one before the grid's boundary) are one point: their covariance is round-off, whose
  // principal axis is arbitrary (45 deg for cxx = cyy = 0). Round-off of the centred sums is
  // ~1e-16 of the mean square radius; one cell of spread is ~1e-4 m^2.
  const double round_off = 1e-12 * (acc.wxx + acc.wyy) / acc.w;
  if (acc.count >= 2 && cxx + cyy > round_off) {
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
  g.buried = (t_x - top_t) * std::max(0.0, sin_rho) > 2.0 * dx;
  const double top = g.buried ? top_t : t_x;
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

namespace {
/// Per marching-cubes corner mask: the distinct face neighbours across the sign-changing edges,
/// in the order the march first reaches them (edge axis a, edge o along the other two axes,
/// then the 2 face neighbours sharing the edge), so that skipping repeats gives the same queue
/// as probing the face neighbours of every edge. At most 6.
/// The diagonal cell across an edge (the 4th cell sharing it) is left out: both face
/// neighbours share that edge too, so they are surface cells, and every constraint of the
/// march is convex in the cell centre (half-spaces of the tool plane and the march, the grid
/// box, and the strip |s - s_mid| < w_s/2 + dx/2, which is at least 2 dx wide while the two
/// face neighbours' s differ by at most sqrt(2) dx): whenever the cell and its diagonal
/// neighbour pass, one face neighbour passes too. So a slice's own march reaches the same
/// cells as through all 18 edge-sharing neighbours, with about half the probes (the shared
/// march's union of windows is not convex at its steps: docs/slope_estimation.md section 2). A strip narrower than
/// sqrt(2) dx (w_s < 0.41 dx) breaks the argument: such frames use the full table (faces_only
/// false), whose repeats are skipped in the same first-reached order.
struct NeighbourTable {
  std::array<uint8_t, 256> count{};
  std::array<std::array<std::array<int8_t, 3>, 18>, 256> offset{};
  std::array<std::array<int16_t, 18>, 256> delta{};  ///< the offset as a page-local index step
  std::array<std::array<uint8_t, 18>, 256> code{};   ///< the offset's code (d + 1) . (1, 3, 9)
  /// The directions the offsets step in: bit 2a for -1 along axis a, bit 2a + 1 for +1.
  std::array<uint8_t, 256> directions{};

  explicit NeighbourTable(bool faces_only) {
    for (int mask = 0; mask < 256; ++mask) {
      std::array<bool, 27> seen{};
      int n = 0;
      for (int a = 0; a < 3; ++a) {
        const int b = (a + 1) % 3, e = (a + 2) % 3;
        for (int o = 0; o < 4; ++o) {
          const int c0 = ((o & 1) << b) | (((o >> 1) & 1) << e);
          const int c1 = c0 | (1 << a);
          if (((mask >> c0) & 1) == ((mask >> c1) & 1)) continue;  // no sign change
          const int o1 = o & 1, o2 = (o >> 1) & 1;
          for (int p = 0; p < 4; ++p) {
            const int db = o1 - 1 + (p & 1), de = o2 - 1 + ((p >> 1) & 1);
            // The cell itself, and the diagonal cell across the edge: that one is reached
            // through either face neighbour, which shares the same sign-changing edge (see
            // the table's comment).
            if (db == 0 && de == 0) continue;
            if (faces_only && db != 0 && de != 0) continue;
            std::array<int8_t, 3> d{0, 0, 0};
            d[size_t(b)] = int8_t(db);
            d[size_t(e)] = int8_t(de);
            const int code = (d[0] + 1) + 3 * (d[1] + 1) + 9 * (d[2] + 1);
            if (seen[size_t(code)]) continue;
            seen[size_t(code)] = true;
            delta[size_t(mask)][size_t(n)] = int16_t(d[0] + 8 * d[1] + 64 * d[2]);
            this->code[size_t(mask)][size_t(n)] = uint8_t(code);
            for (int ax = 0; ax < 3; ++ax) {
              if (d[size_t(ax)] != 0) directions[size_t(mask)] |= uint8_t(1 << (2 * ax + (d[size_t(ax)] > 0)));
            }
            offset[size_t(mask)][size_t(n++)] = d;
          }
        }
      }
      count[size_t(mask)] = uint8_t(n);
    }
  }
};
/// Per marching-cubes corner mask, the direction from its soil corners to its air corners
/// (unit; zero when they balance): the side its surface faces, to within the cell.
struct MaskNormals {
  std::array<Vec3, 256> n;
  MaskNormals() {
    for (int mask = 0; mask < 256; ++mask) {
      Vec3 m = Vec3::Zero();
      for (int q = 0; q < 8; ++q) {
        const Vec3 o((q & 1) - 0.5, ((q >> 1) & 1) - 0.5, ((q >> 2) & 1) - 0.5);
        m += ((mask >> q) & 1) ? Vec3(-o) : o;
      }
      const double norm = m.norm();
      n[size_t(mask)] = norm > 1e-12 ? Vec3(m / norm) : Vec3(Vec3::Zero());
    }
  }
};
const MaskNormals kMaskNormal;
// At namespace scope, built when the library loads: a function-local static costs a guard
// check per call, and the march asks once per visited cell.
const NeighbourTable kFaceTable(true), kEdgeTable(false);
/// Per page-local cell index (x fastest): its sides on the page's border, bit 2a for the low
/// side along axis a and bit 2a + 1 for the high one, as in NeighbourTable::directions.
/// Also the axes along which it lies in the page's last layer (bit a), as touch() reads.
struct BorderTable {
  std::array<uint8_t, 512> sides{};
  std::array<uint8_t, 512> last{};
  BorderTable() {
    for (int local = 0; local < 512; ++local) {
      const int li = local & 7, lj = (local >> 3) & 7, lk = local >> 6;
      sides[size_t(local)] = uint8_t(int(li == 0) | int(li == 7) << 1 | int(lj == 0) << 2 | int(lj == 7) << 3 |
                                     int(lk == 0) << 4 | int(lk == 7) << 5);
      last[size_t(local)] = uint8_t(int(li == 7) | int(lj == 7) << 1 | int(lk == 7) << 2);
    }
  }
};
const BorderTable kBorder;
inline const NeighbourTable& neighbourTable(bool faces_only) { return faces_only ? kFaceTable : kEdgeTable; }

/// Pages kept before the cache is dropped (each holds 8^3 cells of 40 bytes: 2048 pages are
/// 40 MB). With idle pages recycled (recyclePage) the cache holds the pages around the tool,
/// not every page a long cut touches (about 500 in experiments/flat_cut.json's 4 m).
constexpr size_t kMaxPages = 2048;
}  // namespace

void SlopeEstimator::clearCache() {
  cache_grid_ = nullptr;
  page_of_block_.clear();
  pages_.clear();
  page_cells_.clear();
  last_block_ = size_t(-1);
  last_page_ = -1;
  recycle_hand_ = 0;
  pages_recycled_ = 0;
  slots_.clear();
  free_slots_.clear();
  step_ = 0;
  visit_counter_ = 0;
}

void SlopeEstimator::begin(const SparseGrid& grid, const SlicingFrame& frame, const SlopeOptions& options) {
  // The cached cell data is valid for the grid it was read from only.
  const bool same = cache_grid_ == &grid && cache_dims_ == grid.dims() && cache_origin_ == grid.origin() &&
                    cache_dx_ == grid.dx() && grid.version() >= cache_version_;
  if (!same || pages_.size() > kMaxPages || step_ > (1 << 30) || visit_counter_ > (1 << 30)) {
    clearCache();
    const Vec3i& b = grid.blockDims();
    page_of_block_.assign(size_t(b.x()) * size_t(b.y()) * size_t(b.z()), -1);
    cache_grid_ = &grid;
    cache_dims_ = grid.dims();
    cache_origin_ = grid.origin();
    cache_dx_ = grid.dx();
    // Cell centres per axis, grid_->position(i, j, k) + (dx / 2)(1, 1, 1) per component.
    const double dx = grid.dx(), half = 0.5 * dx;
    const Vec3& o = grid.origin();
    for (int a = 0; a < 3; ++a) {
      std::vector<double>& centre = a == 0 ? centre_x_ : a == 1 ? centre_y_ : centre_z_;
      centre.resize(size_t(grid.dims()[a]));
      for (int i = 0; i < grid.dims()[a]; ++i) centre[size_t(i)] = (o[a] + dx * double(i)) + half;
    }
    uniform_air_.assign(size_t(kPageCells), float(grid.dx()));
    uniform_soil_.assign(size_t(kPageCells), -float(grid.dx()));
  }
  cache_version_ = grid.version();
  grid_ = &grid;
  frame_ = &frame;
  options_ = options;
  const double dx = grid.dx();
  // A cell whose centre lies w_s/2 + dx/2 from the mid-plane touches the slice's width only
  // with its face: its overlap, the strip factor of its weight (edgeWeight), is 0, and it is
  // not in the strip. Without the 1e-9 dx such a cell (every other column where dx = w_s / 2,
  // as in the experiments) fell in or out with the round-off of its s, which differed in a
  // scene rotated by 90 deg (docs/slope_estimation.md section 2, "The sample of a cell").
  half_window_ = 0.5 * frame.slice_width + 0.5 * dx - 1e-9 * dx;
  faces_only_ = !all_edge_neighbours_ && 2.0 * half_window_ >= std::sqrt(2.0) * dx;  // see NeighbourTable
  march_margin_ = 0.5 * dx * frame.plane_normal.lpNorm<1>();
  sample_margin_ = march_margin_ + dx;
  // A step between two cells too near the tool plane to be sampled goes down the face when it
  // goes down the tool line b and not away from the plane (docs/slope_estimation.md section 2,
  // "The face below the lip"); 1e-6 of the step keeps round-off in n_t and b from deciding.
  for (int code = 0; code < 27; ++code) {
    const Vec3 o(double(code % 3 - 1), double((code / 3) % 3 - 1), double(code / 9 - 1));
    const double length = o.norm(), tol = 1e-6 * length;
    descends_[size_t(code)] = !whole_face_ && o.dot(frame.tool_up) < -tol && o.dot(frame.plane_normal) <= tol;
  }
  for (int mask = 0; mask < 256; ++mask) faces_tool_[size_t(mask)] = kMaskNormal.n[size_t(mask)].dot(frame.plane_normal) < -0.5;
  ++step_;
  touched_ = 0;
  samples_.clear();
  seeds_.clear();
  slice_seeds_built_ = false;
  queue_.clear();
}

bool SlopeEstimator::inWindow(int index, double s) const {
  return std::abs(s - frame_->midS(index)) < half_window_;
}

// A row of cells enters or leaves a slice's samples whenever a cell centre crosses one of
// the march's bounds; with a hard cut each crossing moved L at once. Where the strip's bound
// falls on cell centres (the blade aligned with the grid) a whole column across the march
// flipped with a 1e-16 turn of the width axis, and on the dome's far flank alpha jumped by
// 0.3-0.6 deg from step to step, which flipped delta' (Eq. 3 at v_bw ~ 0).
double SlopeEstimator::edgeWeight(int index, double s, double distance, double base, const SliceWindow& window) const {
  return edgeWeightAt(frame_->midS(index), s, distance, base, window);
}

// Inline: only this file calls it, once per sample and slice in the shared march.
[[gnu::always_inline]] inline double SlopeEstimator::edgeWeightAt(double mid, double s, double distance, double base,
                                                                  const SliceWindow& window) const {
  const double dx = grid_->dx();
  const double half = 0.5 * frame_->slice_width;
  const double lo = std::max(s - 0.5 * dx, mid - half), hi = std::min(s + 0.5 * dx, mid + half);
  const double strip = std::max(0.0, hi - lo) / dx;  // the cell's share of the strip
  double far = 1.0;
  if (window.fade > 0.0) {
    far = std::clamp((window.march - distance) / window.fade, 0.0, 1.0);
    // Below the wedge's base (rare: above it the factor is 1), fading over the margin too.
    if (base < window.base_c) far *= (base - window.baseLimit()) / window.fade;
  }
  return nearRamp(distance) * far * strip;
}

// A page none of whose cells was read in the last kIdleSteps steps (the march has left it
// behind) is given to the next new block instead of a fresh allocation: the estimator's memory
// then stays that of the region around the tool. Fresh memory costs a page fault per 4 kB on
// first touch, about 12 us each on this project's virtual machines, and a march moving 1 cm
// per step allocated 1-2 new pages (20 kB each) and ~200 new slots per step
// (docs/performance.md). The page forgets its cells (read again on their next touch) and the
// neighbour links to and from it; results do not depend on the cache.
int32_t SlopeEstimator::recyclePage() {
  constexpr int kIdleSteps = 16;
  constexpr size_t kTries = 64;  // pages looked at per new block (a clock hand over pages_)
  const size_t n = pages_.size();
  for (size_t t = 0; t < std::min(n, kTries); ++t) {
    const size_t id = recycle_hand_++ % n;
    Page& p = pages_[id];
    if (p.checked >= step_ - kIdleSteps) continue;
    const Vec3i& bd = grid_->blockDims();
    auto blockIndex = [&](const Vec3i& q) {
      return (size_t(q.z()) * size_t(bd.y()) + size_t(q.y())) * size_t(bd.x()) + size_t(q.x());
    };
    page_of_block_[blockIndex(p.block)] = -1;
    // Links of the neighbour pages to this one (code of the offset from them: 26 - own code).
    for (int code = 0; code < 27; ++code) {
      if (code == 13) continue;
      const Vec3i o(code % 3 - 1, (code / 3) % 3 - 1, code / 9 - 1);
      const Vec3i q = p.block + o;
      if ((q.array() < 0).any() || q.x() >= bd.x() || q.y() >= bd.y() || q.z() >= bd.z()) continue;
      const int32_t qid = page_of_block_[blockIndex(q)];
      if (qid >= 0) pages_[size_t(qid)].near[size_t(26 - code)] = -2;
    }
    for (int c = 0; c < kPageCells; ++c) {
      releaseSlot(p.cells[size_t(c)]);
      p.cells[size_t(c)] = Cell{};
    }
    p.versions = {};
    p.generation = 1;
    p.changed = {};
    p.changed_max = {};
    p.checked = -1;
    if (last_page_ == int(id)) last_block_ = size_t(-1);
    ++pages_recycled_;
    return int32_t(id);
  }
  return -1;
}

int SlopeEstimator::pageOf(int bi, int bj, int bk) {
  const Vec3i& bd = grid_->blockDims();
  const size_t b = (size_t(bk) * size_t(bd.y()) + size_t(bj)) * size_t(bd.x()) + size_t(bi);
  int32_t id = page_of_block_[b];
  if (id < 0) {
    id = recyclePage();
    if (id < 0) {
      id = int32_t(pages_.size());
      pages_.emplace_back();
      pages_.back().cells = std::make_unique<Cell[]>(kPageCells);  // generation 0: read on first touch
      page_cells_.push_back(pages_.back().cells.get());
    }
    page_of_block_[b] = id;
    pages_[size_t(id)].block = Vec3i(bi, bj, bk);
    pages_[size_t(id)].near.fill(-2);
  }
  Page& page = pages_[size_t(id)];
  if (page.checked != step_) {
    // Once per step: the 8 blocks the page's cells read (the cells of the last layer reach
    // into the next block), their versions (a change invalidates the page's grid data) and
    // their values for this step (the grid does not change until the next begin()).
    page.checked = step_;
    const float air = float(grid_->dx());
    unsigned changed = 0;
    for (int t = 0; t < 8; ++t) {
      const int x = bi + (t & 1), y = bj + ((t >> 1) & 1), z = bk + ((t >> 2) & 1);
      uint32_t version = 0;
      page.data[size_t(t)] = nullptr;
      page.uniform[size_t(t)] = air;
      if (x < bd.x() && y < bd.y() && z < bd.z()) {
        version = grid_->blockVersion(x, y, z);
        page.data[size_t(t)] = grid_->blockData(x, y, z);
        if (grid_->blockState(x, y, z) == SparseGrid::BlockState::Soil) page.uniform[size_t(t)] = -air;
      }
      page.read[size_t(t)] = page.data[size_t(t)]       ? page.data[size_t(t)]
                             : page.uniform[size_t(t)] < 0.0f ? uniform_soil_.data()
                                                          : uniform_air_.data();
      if (version != page.versions[size_t(t)]) {
        page.versions[size_t(t)] = version;
        changed |= 1u << t;
      }
    }
    if (changed) {
      ++page.generation;
      for (int t = 0; t < 8; ++t) {
        if ((changed >> t) & 1) page.changed[size_t(t)] = page.generation;
      }
      for (int code = 0; code < 8; ++code) {
        uint32_t m = 0;
        for (int t = 0; t < 8; ++t) {
          if ((t & code) == t) m = std::max(m, page.changed[size_t(t)]);
        }
        page.changed_max[size_t(code)] = m;
      }
    }
  }
  return id;
}

namespace {
/// Local index step from a cell's corner 0 to its corner q, for a cell in the page's last
/// layer along the axes of `code` (bit a set): along such an axis the corner wraps to local
/// index 0 of the next block (a step of 1 - kPage), else it steps by 1.
constexpr std::array<std::array<int, 8>, 8> cornerSteps() {
  constexpr int kP = SparseGrid::kBlock;
  std::array<std::array<int, 8>, 8> t{};
  for (int code = 0; code < 8; ++code)
    for (int q = 0; q < 8; ++q) {
      int step = 0, stride = 1;
      for (int a = 0; a < 3; ++a, stride *= kP) {
        if ((q >> a) & 1) step += ((code >> a) & 1 ? 1 - kP : 1) * stride;
      }
      t[size_t(code)][size_t(q)] = step;
    }
  return t;
}
constexpr std::array<std::array<int, 8>, 8> kCornerStep = cornerSteps();
}  // namespace

inline bool SlopeEstimator::readCorners(const Page& page, int li, int lj, int lk, std::array<float, 8>& v) const {
  if (li < kPage - 1 && lj < kPage - 1 && lk < kPage - 1) {
    // All corners in the page's own block (7/8 of the cells in each direction).
    const float* data = page.data[0];
    if (!data) return false;
    const float* p = data + (lk * kPage + lj) * kPage + li;
    for (int q = 0; q < 8; ++q) v[size_t(q)] = p[(q & 1) + ((q >> 1) & 1) * kPage + ((q >> 2) & 1) * kPage * kPage];
    return true;
  }
  // A corner q steps into the next block along the axes of `code` (bit a: the cell is in the
  // page's last layer along axis a) it moves along: it reads block t = q & code, at the local
  // index of the cell plus kCornerStep[code][q].
  // A uniform block reads from a block of its value (Page::read), so that the loop has no
  // branch: the same values.
  const int code = int(li == kPage - 1) | (int(lj == kPage - 1) << 1) | (int(lk == kPage - 1) << 2);
  const int base = (lk * kPage + lj) * kPage + li;
  const std::array<int, 8>& step = kCornerStep[size_t(code)];
  for (int q = 0; q < 8; ++q) v[size_t(q)] = page.read[size_t(q & code)][base + step[size_t(q)]];
  return true;
}

namespace {
/// a == b element by element (the floats' ==, as std::array's: -0 equals +0), in two SSE2
/// compares instead of a loop of eight.
inline bool sameCorners(const std::array<float, 8>& a, const std::array<float, 8>& b) {
  const __m128 lo = _mm_cmpeq_ps(_mm_loadu_ps(a.data()), _mm_loadu_ps(b.data()));
  const __m128 hi = _mm_cmpeq_ps(_mm_loadu_ps(a.data() + 4), _mm_loadu_ps(b.data() + 4));
  return _mm_movemask_ps(_mm_and_ps(lo, hi)) == 0xF;
}
}  // namespace

inline void SlopeEstimator::recheckSlot(Cell& c, const std::array<float, 8>& v) {
  if (c.slot < 0) {
    if (free_slots_.empty()) {
      c.slot = int32_t(slots_.size());
      slots_.emplace_back();
    } else {
      c.slot = free_slots_.back();
      free_slots_.pop_back();
    }
    slots_[size_t(c.slot)].corners = v;
    slots_[size_t(c.slot)].valid = false;
  } else if (!sameCorners(slots_[size_t(c.slot)].corners, v)) {
    slots_[size_t(c.slot)].corners = v;
    slots_[size_t(c.slot)].valid = false;
  }
  c.flags &= uint8_t(~kRecheck);
}

// The frame data of a surface cell for this step: s, distance, kMarchable and kSampleable;
// true when sampleable.
[[gnu::always_inline]] inline bool SlopeEstimator::placeCell(Cell& c, int i, int j, int k) {
  // The centre, grid_->position(i, j, k) + (dx / 2)(1, 1, 1), per component: as a Vec3 it was
  // stored in two 8-byte halves and read back in one 16-byte load, a store-forwarding stall
  // per cell (docs/performance.md "Store-forwarding stalls"). The same values.
  // Read from tables of those values (centre_x_ ..., formed with the same expression).
  const double x = centre_x_[size_t(i)], y = centre_y_[size_t(j)], z = centre_z_[size_t(k)];
  c.s = frame_->sCoordinate(x, y, z);
  const double distance = frame_->planeDistance(x, y, z);
  c.distance = distance;
  if (distance > -march_margin_ && distance <= options_.march) {
    c.flags |= kMarchable;
    if (distance > sample_margin_) {
      c.flags |= kSampleable;
      return true;
    }
  }
  return false;
}

// touch() of a cell whose grid data is stale (out of line: about half the touches).
void SlopeEstimator::touchStale(Cell& c, Page& page, int i, int j, int k) {
  const int li = i & (kPage - 1), lj = j & (kPage - 1), lk = k & (kPage - 1);
  c.generation = page.generation;
  const Vec3i& d = grid_->dims();
  // Cells with a corner outside the grid are not marched: outside reads as air, so the
  // grid's side faces would look like vertical soil faces.
  const bool interior = i >= 0 && j >= 0 && k >= 0 && i + 1 < d.x() && j + 1 < d.y() && k + 1 < d.z();
  c.mask = 0;
  c.flags = 0;
  std::array<float, 8> v;
  if (!interior || !readCorners(page, li, lj, lk, v)) {  // uniform: no surface
    releaseSlot(c);
    return;
  }
  const int mask = cellMask(v);
  if (mask == 0 || mask == 255) {
    releaseSlot(c);
    return;
  }
  c.mask = uint8_t(mask);
  // The sample's store (the slot) is compared with these corners below when the cell can be
  // sampled this step, else when it is sampled (sampleOf): the cells of the carved face
  // change every step and are marched through but not sampled.
  c.flags = kSurface | kRecheck;
  if (placeCell(c, i, j, k)) recheckSlot(c, v);
}

// Inlined into its callers (the march touches each cell it probes once per step): the cells
// whose grid data is current only compute their frame data.
[[gnu::always_inline]] inline void SlopeEstimator::touch(Cell& c, Page& page, int local, int i, int j, int k) {
  ++touched_;
  c.step = step_;
  c.sample = -1;
  // The grid data is stale when a block the cell reads changed after it was read: its own
  // block, and the next one along each axis where the cell is in the page's last layer.
  const int code = kBorder.last[size_t(local)];
  if (c.generation == 0 || page.changed_max[size_t(code)] > c.generation) {
    touchStale(c, page, i, j, k);
    return;
  }
  c.flags &= kSurface | kRecheck;
  if (c.flags & kSurface) placeCell(c, i, j, k);
}

void SlopeEstimator::releaseSlot(Cell& c) {
  if (c.slot < 0) return;
  free_slots_.push_back(c.slot);
  c.slot = -1;
}

int SlopeEstimator::cellId(int i, int j, int k) {
  const Vec3i& d = grid_->dims();
  // Only cells with every corner in the grid can be marched (see touch()).
  if (i < 0 || j < 0 || k < 0 || i + 1 >= d.x() || j + 1 >= d.y() || k + 1 >= d.z()) return -1;
  const Vec3i& bd = grid_->blockDims();
  const size_t b = (size_t(k >> 3) * size_t(bd.y()) + size_t(j >> 3)) * size_t(bd.x()) + size_t(i >> 3);
  int page = last_page_;
  if (b != last_block_ || pages_[size_t(page)].checked != step_) {
    page = pageOf(i >> 3, j >> 3, k >> 3);
    last_block_ = b;
    last_page_ = page;
  }
  const int local = ((k & 7) * kPage + (j & 7)) * kPage + (i & 7);
  Page& p = pages_[size_t(page)];
  Cell& c = p.cells[size_t(local)];
  if (c.step != step_) touch(c, p, local, i, j, k);
  return page * kPageCells + local;
}

const SlopeEstimator::Slot& SlopeEstimator::slotOfSlow(int cell_id) {
  Cell& c = cell(cell_id);
  const Page& page = pages_[size_t(cell_id) / kPageCells];
  const int local = int(size_t(cell_id) % kPageCells);
  const Vec3i q(page.block.x() * kPage + (local & 7), page.block.y() * kPage + ((local >> 3) & 7),
                page.block.z() * kPage + (local >> 6));
  if (c.flags & kRecheck) {
    // The corners read by the last touch that found the cell stale (the grid has not changed
    // around it since: a change makes the cell stale again), against those of the sample.
    std::array<float, 8> v;
    readCorners(page, local & 7, (local >> 3) & 7, local >> 6, v);  // not uniform: a surface cell
    recheckSlot(c, v);
  }
  Slot& slot = slots_[size_t(c.slot)];
  if (!slot.valid) {
    const std::array<float, 8>& v = slot.corners;
    const double dx = grid_->dx();
    slot.position = cellSurfacePoint(v, grid_->position(q.x(), q.y(), q.z()), dx);
    // Trilinear gradient at the centre: the mean of the four corner differences per axis.
    Vec3 grad = Vec3::Zero();
    for (int m = 0; m < 8; ++m) {
      for (int a = 0; a < 3; ++a) grad[a] += ((m >> a) & 1 ? 1.0 : -1.0) * v[size_t(m)];
    }
    const double gn = grad.norm();
    slot.normal = gn > 0.0 ? Vec3(grad / gn) : Vec3(Vec3::Zero());
    slot.valid = true;
  }
  return slot;
}

int SlopeEstimator::sampleOf(int cell_id) {
  Cell& c = cell(cell_id);
  if (c.sample >= 0) return c.sample;
  const Slot& slot = slotOf(cell_id);
  SurfaceSample s;
  s.position = slot.position;
  s.normal = slot.normal;
  s.distance = frame_->planeDistance(s.position);
  samples_.push_back(s);
  c.sample = int(samples_.size()) - 1;
  return c.sample;
}

void SlopeEstimator::seed(const std::vector<RemovedSample>& removed) {
  seed(removed, frame_->index_min, frame_->index_max);
}

void SlopeEstimator::seed(const std::vector<RemovedSample>& removed, int k_lo, int k_hi) {
  seed_floor_.clear();
  seedCells(removed, k_lo, k_hi);
}

void SlopeEstimator::seed(const std::vector<RemovedSample>& removed, int k_lo, int k_hi,
                          const std::vector<SliceWindow>& windows) {
  // Per slice, the lowest face floor of the slices whose strips can hold a cell around a
  // vertex in it (a cell's s lies within dx sqrt(3) / 2 of its vertex's; the strips reach
  // half_window_ from their mid-planes): a vertex's cells below it are not seeded.
  const int n = frame_->count();
  const double ws = frame_->slice_width, reach = half_window_ + grid_->dx();
  const int spread = int(std::ceil(reach / ws)) + 1;
  const double cell_half_t = 0.5 * grid_->dx() * frame_->tool_up.lpNorm<1>();  // [m]
  seed_floor_.assign(size_t(n), std::numeric_limits<double>::infinity());
  for (int q = 0; q < n; ++q) {
    const int k = frame_->index_min + q;
    if (k < k_lo - spread || k > k_hi + spread) continue;
    double lowest = std::numeric_limits<double>::infinity();
    for (int m = std::max(k_lo, k - spread); m <= std::min(k_hi, k + spread); ++m) {
      lowest = std::min(lowest, m - frame_->index_min < int(windows.size())
                                    ? windows[size_t(m - frame_->index_min)].face_floor
                                    : -std::numeric_limits<double>::infinity());
    }
    // Compared with a cell's centre below, the floor is lowered by the cell's half extent
    // along the tool line b: a removed vertex up to a cell above the ground puts the highest
    // P_t up to dx / sin(angle) above the lip (faceFloor), the floor then at the lip itself,
    // and the centres of the lip's own cells lie below it. Then every lip cell too near the
    // tool plane to be sampled was dropped, no march reached the ground, and the slices had no
    // samples and no force (flat_cut at dt 0.03 s, 0.6 dx per step: every fifth step).
    seed_floor_[size_t(q)] = lowest - cell_half_t;
  }
  seedCells(removed, k_lo, k_hi);
}

namespace {
/// Per skip pattern of seed() (bit a: the cells with offset 0 along axis a were seen from
/// v - e_a), the corners q it still looks at, those with every bit of the pattern set, in
/// increasing order: entry 0 is their count.
constexpr std::array<std::array<uint8_t, 9>, 8> seedCorners() {
  std::array<std::array<uint8_t, 9>, 8> t{};
  for (unsigned skip = 0; skip < 8; ++skip) {
    uint8_t n = 0;
    for (unsigned q = 0; q < 8; ++q) {
      if ((q & skip) == skip) t[skip][++n] = uint8_t(q);
    }
    t[skip][0] = n;
  }
  return t;
}
constexpr std::array<std::array<uint8_t, 9>, 8> kSeedCorners = seedCorners();
}  // namespace

void SlopeEstimator::seedCells(const std::vector<RemovedSample>& removed, int k_lo, int k_hi) {
  // The 8 cells around a vertex have centres within dx sqrt(3) / 2 of it, so their s lies
  // within that of the vertex's; a cell is wanted only inside a strip of k_lo..k_hi widened
  // by half_window_ - w_s / 2 (marchShared's forSlices).
  const double reach = half_window_ - 0.5 * frame_->slice_width + grid_->dx();
  const double s_lo = k_lo * frame_->slice_width - reach, s_hi = (k_hi + 1) * frame_->slice_width + reach;
  const bool all = k_lo <= frame_->index_min && k_hi >= frame_->index_max;
  const int seeded = visit_counter_++;  // marks the seeds (estimate() uses later visit ids)
  // A seed must be marchable, so its centre lies within (-march_margin_, march] of the tool
  // plane (touch()). The 8 cells around a vertex have centres at the vertex + dx (o - 1/2),
  // o in {0,1}^3: their distances are the vertex's plus a constant per corner. Cells that
  // are clearly outside that range (by more than 1e-9 m, far above the round-off of the two
  // forms) are not touched at all: about half of them lie behind the plane.
  const double dx = grid_->dx();
  std::array<double, 8> corner_offset{}, corner_t{};
  for (int q = 0; q < 8; ++q) {
    const Vec3 o((q & 1) - 0.5, ((q >> 1) & 1) - 0.5, ((q >> 2) & 1) - 0.5);
    corner_offset[size_t(q)] = dx * o.dot(frame_->plane_normal);
    corner_t[size_t(q)] = dx * o.dot(frame_->tool_up);
  }
  const bool floors = !seed_floor_.empty();
  const double max_corner_offset = *std::max_element(corner_offset.begin(), corner_offset.end()),
               max_corner_t = *std::max_element(corner_t.begin(), corner_t.end());
  constexpr double kSlack = 1e-9;  // [m]
  const Vec3i& d = grid_->dims();
  // A cell around vertex v is also a cell around its neighbours v - e_a along each axis a (the
  // cells whose offset along a is 0 are, for v - e_a, those whose offset is 1). A second look
  // at a cell pushes nothing: it is a seed already, or it is not marchable (the distance
  // filter below only drops cells that are not). So the cells that a neighbour v - e_a which
  // was looked at before (earlier in the list and inside the slice range) has already seen
  // are skipped. The removed vertices come in (i, j, k) order, k fastest
  // (CarveResult::removed): v - e_z is the entry just before v, and v - e_y, v - e_x are found
  // by two cursors that only move forward. For a list in another order the cursors find fewer
  // neighbours and fewer cells are skipped; the seeds are the same. With face floors a cell
  // that v - e_a dropped for its floor may pass the lower floor of a neighbour in another
  // slice and is still skipped: a vertex's floor is the lowest of every slice whose strip can
  // hold one of its cells, so a cell it drops lies below the floor of each slice that holds
  // it, and is no seed that any slice wants (the seeds then may depend on the list's order).
  const size_t count = removed.size();
  looked_.assign(count, 0);
  auto before = [](const Vec3i& a, const Vec3i& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() != b.y() ? a.y() < b.y() : a.z() < b.z();
  };
  size_t cursor_y = 0, cursor_x = 0;  // first entries not before v - e_y, v - e_x
  auto seenBefore = [&](size_t& cursor, const Vec3i& target, size_t n) {
    while (cursor < n && before(removed[cursor].vertex, target)) ++cursor;
    return cursor < n && removed[cursor].vertex == target && looked_[cursor];
  };
  Vec3i previous(-2, -2, -2);
  for (size_t n = 0; n < count; ++n) {
    const RemovedSample& r = removed[n];
    const double s = (!all || floors) ? frame_->sCoordinate(r.position) : 0.0;
    if (!all && (s < s_lo || s > s_hi)) continue;
    looked_[n] = 1;
    const double base = frame_->planeDistance(r.position);
    // The face floor below which the vertex's cells that cannot be sampled are not seeded.
    double floor = -std::numeric_limits<double>::infinity(), base_t = 0.0;
    if (floors) {
      const int k = std::clamp(frame_->sliceIndex(s), frame_->index_min, frame_->index_max);
      floor = seed_floor_[size_t(k - frame_->index_min)];
      base_t = (r.position - frame_->plane_point).dot(frame_->tool_up);
      // Every cell of the vertex below the floor and too near the plane to be sampled (the
      // corner loop below would drop each of them): nothing to look at (most of a deep face).
      if (base_t + max_corner_t < floor - kSlack && base + max_corner_offset <= sample_margin_ - kSlack) {
        previous = r.vertex;
        continue;
      }
    }
    const int vi = r.vertex.x(), vj = r.vertex.y(), vk = r.vertex.z();
    // Bit a of `skip`: the cells with offset 0 along axis a were seen from v - e_a.
    unsigned skip = 0;
    if (previous == Vec3i(vi, vj, vk - 1)) skip |= 4u;
    if (seenBefore(cursor_y, Vec3i(vi, vj - 1, vk), n)) skip |= 2u;
    if (seenBefore(cursor_x, Vec3i(vi - 1, vj, vk), n)) skip |= 1u;
    previous = r.vertex;
    // The 8 cells share the vertex's page when its local coordinates are all >= 1 (7/8 of
    // the vertices along each axis), and all lie inside the grid when 1 <= v < dims - 1:
    // then one page lookup serves the 8 (what cellId() does per cell).
    const bool same_page = (vi & (kPage - 1)) && (vj & (kPage - 1)) && (vk & (kPage - 1)) && vi + 1 < d.x() &&
                           vj + 1 < d.y() && vk + 1 < d.z();
    Page* page = nullptr;
    int page_id = -1;
    const std::array<uint8_t, 9>& corners = kSeedCorners[skip];
    for (int m = 1; m <= corners[0]; ++m) {
      const int q = corners[m];
      const double distance = base + corner_offset[size_t(q)];
      if (distance <= -march_margin_ - kSlack || distance > options_.march + kSlack) continue;
      if (distance <= sample_margin_ - kSlack && base_t + corner_t[size_t(q)] < floor - kSlack) continue;
      const int ci = vi - 1 + (q & 1), cj = vj - 1 + ((q >> 1) & 1), ck = vk - 1 + ((q >> 2) & 1);
      int id;
      if (same_page) {
        if (!page) {
          id = cellId(ci, cj, ck);  // validates the page for this step
          page_id = id / kPageCells;
          page = &pages_[size_t(page_id)];
        } else {
          const int local = ((ck & 7) * kPage + (cj & 7)) * kPage + (ci & 7);
          Cell& c = page->cells[size_t(local)];
          if (c.step != step_) touch(c, *page, local, ci, cj, ck);
          id = page_id * kPageCells + local;
        }
      } else {
        id = cellId(ci, cj, ck);
      }
      if (id < 0) continue;
      Cell& c = cell(id);
      if (!(c.flags & kMarchable) || c.visit == seeded) continue;
      c.visit = seeded;
      seeds_.push_back(id);
    }
  }
}

void SlopeEstimator::bucketSeeds() {
  slice_seeds_built_ = true;
  const int n = frame_->count();
  if (slice_seeds_.size() < size_t(n)) slice_seeds_.resize(size_t(n));
  for (int q = 0; q < n; ++q) slice_seeds_[size_t(q)].clear();
  const double ws = frame_->slice_width;
  for (int id : seeds_) {
    const double s = cell(id).s;
    // Candidates around the window's reach, each confirmed with the exact window test.
    const int k0 = std::max(frame_->index_min, int(std::floor((s - half_window_) / ws)) - 1);
    const int k1 = std::min(frame_->index_max, int(std::floor((s + half_window_) / ws)) + 1);
    for (int k = k0; k <= k1; ++k) {
      if (inWindow(k, s)) slice_seeds_[size_t(k - frame_->index_min)].push_back(id);
    }
  }
}

SliceWindow fixedWindow(double march, double decay) {
  return SliceWindow{std::min(march, kMarchDecayLengths * decay), decay};
}

SliceWindow wedgeWindow(double reach, double dx, double margin_cells, double fraction, double sin_rho) {
  const double r = std::max(0.0, reach);
  const double margin = std::max(margin_cells * dx * std::clamp(sin_rho, 0.0, 1.0), std::min(margin_cells, 1.0) * dx);
  return SliceWindow{r + margin, std::max(fraction * r, dx), margin};
}

void setWedgeBase(SliceWindow& window, double tip_t, double rho_plus_beta) {
  // The triangle's angles: rho at L x tool line, beta at the front, pi - rho - beta at the tip.
  // The failure line's direction in (D, t) is (sin(rho + beta), -cos(rho + beta)); its normal
  // (cos(rho + beta), sin(rho + beta)) has a positive t, towards L x tool line above the tip.
  const double angle = rho_plus_beta;
  if (!(angle > 0.0 && angle < std::numbers::pi) || !std::isfinite(tip_t)) return;  // no triangle
  window.base_cos = std::cos(angle);
  window.base_sin = std::sin(angle);
  window.base_c = window.base_sin * tip_t;
}

template <class Visit>
[[gnu::always_inline]] inline void SlopeEstimator::forEachNeighbour(int id, Visit&& visit) {
  const NeighbourTable& table = neighbourTable(faces_only_);
  const int mask = cell(id).mask;
  // Cell ids are never negative: unsigned division by the page size is a shift.
  const int page = int(unsigned(id) / unsigned(kPageCells)), local = int(unsigned(id) % unsigned(kPageCells));
  const int li = local & 7, lj = (local >> 3) & 7, lk = local >> 6;
  const int n = table.count[size_t(mask)];
  static_assert(kPage == 8, "kBorder is built for pages of 8^3 cells");
  const int border = kBorder.sides[size_t(local)];  // the cell's sides on the page's border
  if ((table.directions[size_t(mask)] & border) == 0) {
    // Every neighbour is in the same page (validated this step with the current cell).
    Page& p = pages_[size_t(page)];
    for (int t = 0; t < n; ++t) {
      const int nlocal = local + table.delta[size_t(mask)][size_t(t)];
      Cell& nc = p.cells[size_t(nlocal)];
      if (nc.step != step_) {
        touch(nc, p, nlocal, p.block.x() * kPage + (nlocal & 7), p.block.y() * kPage + ((nlocal >> 3) & 7),
              p.block.z() * kPage + (nlocal >> 6));
      }
      visit(page * kPageCells + nlocal, nc, int(table.code[size_t(mask)][size_t(t)]));
    }
    return;
  }
  for (int t = 0; t < n; ++t) {
    const std::array<int8_t, 3>& o = table.offset[size_t(mask)][size_t(t)];
    const int x = li + o[0], y = lj + o[1], z = lk + o[2];
    int nid;
    Cell* ncell;
    if (((x | y | z) & ~7) == 0) {
      // Same page (validated this step with the current cell).
      nid = page * kPageCells + ((z * kPage + y) * kPage + x);
      Page& p = pages_[size_t(page)];
      Cell& same = p.cells[size_t(nid - page * kPageCells)];
      if (same.step != step_) touch(same, p, (z * kPage + y) * kPage + x, p.block.x() * kPage + x, p.block.y() * kPage + y, p.block.z() * kPage + z);
      ncell = &same;
    } else {
      // A neighbour page (blocks -1..1 along each axis): remembered per page. Outside the
      // grid there is none: the march stops at the grid's boundary (unknown ground).
      const int bx = x >> 3, by = y >> 3, bz = z >> 3;  // arithmetic shift: -1, 0 or 1
      const size_t code = size_t((bx + 1) + 3 * (by + 1) + 9 * (bz + 1));
      int np = pages_[size_t(page)].near[code];
      if (np == -2) {
        const Vec3i nb = pages_[size_t(page)].block + Vec3i(bx, by, bz);
        const Vec3i& bd = grid_->blockDims();
        const bool in = nb.x() >= 0 && nb.y() >= 0 && nb.z() >= 0 && nb.x() < bd.x() && nb.y() < bd.y() && nb.z() < bd.z();
        np = in ? pageOf(nb.x(), nb.y(), nb.z()) : -1;  // may grow pages_
        pages_[size_t(page)].near[code] = np;
      }
      if (np < 0) continue;
      if (pages_[size_t(np)].checked != step_) {
        const Vec3i nb = pages_[size_t(np)].block;
        pageOf(nb.x(), nb.y(), nb.z());  // revalidate for this step
      }
      Page& p = pages_[size_t(np)];
      const int lx = x & 7, ly = y & 7, lz = z & 7;
      const int nlocal = (lz * kPage + ly) * kPage + lx;
      Cell& other = p.cells[size_t(nlocal)];
      if (other.step != step_) touch(other, p, nlocal, p.block.x() * kPage + lx, p.block.y() * kPage + ly, p.block.z() * kPage + lz);
      nid = np * kPageCells + nlocal;
      ncell = &other;
    }
    visit(nid, *ncell, int(table.code[size_t(mask)][size_t(t)]));
  }
}

SlopeLine SlopeEstimator::estimate(int index, std::vector<int>* sample_ids) {
  return estimate(index, SliceWindow{options_.march, options_.decay}, sample_ids);
}

SlopeLine SlopeEstimator::estimate(int index, const SliceWindow& window, std::vector<int>* sample_ids) {
  const int visit = visit_counter_++;
  const double mid_s = frame_->midS(index);
  const double march = window.march;
  queue_.clear();
  if (!slice_seeds_built_) bucketSeeds();
  const bool bucketed = index >= frame_->index_min && index <= frame_->index_max;
  for (int id : bucketed ? slice_seeds_[size_t(index - frame_->index_min)] : seeds_) {
    Cell& c = cell(id);
    if (c.visit == visit || !(std::abs(c.s - mid_s) < half_window_) || !(c.distance <= march)) continue;
    c.visit = visit;
    queue_.push_back(id);
  }
  LineAccumulator acc;
  const Vec3 mid = frame_->midOrigin(index);
  for (size_t head = 0; head < queue_.size(); ++head) {
    const int id = queue_[head];
    if (cell(id).flags & kSampleable) {
      const int sid = sampleOf(id);
      const SurfaceSample& s = samples_[size_t(sid)];
      const double facing = facingWeight(s.normal.dot(frame_->up));
      // Below the wedge's base: marched through, not summed (SliceWindow::base_c).
      const double base = window.base_cos * s.distance + window.base_sin * frame_->lineCoordinate(s.position);
      if (base >= window.baseLimit()) {
        const Vec3 r = s.position - mid;
        const double w = expNoErrno(-std::max(0.0, s.distance) / window.decay);
        acc.add(Vec2(r.dot(frame_->h_axis), r.dot(frame_->up)),
                Vec2(s.normal.dot(frame_->h_axis), s.normal.dot(frame_->up)),
                w * facing * edgeWeight(index, cell(id).s, cell(id).distance, base, window), w);
        if (sample_ids) sample_ids->push_back(sid);
      }
      if (facing == 0.0) continue;  // an underside: the march does not go on through it
    }
    const bool face = !(cell(id).flags & kSampleable) && faces_tool_[cell(id).mask];
    forEachNeighbour(id, [&](int nid, Cell& nc, int code) __attribute__((always_inline)) {
      if (nc.visit == visit || !(nc.flags & kMarchable) || !(std::abs(nc.s - mid_s) < half_window_) ||
          !(nc.distance <= march) || (face && !(nc.flags & kSampleable) && descends_[size_t(code)])) {
        return;
      }
      nc.visit = visit;
      queue_.push_back(nid);
    });
  }
  return fitSlopeLine(acc);
}

void SlopeEstimator::marchShared(const std::vector<SliceWindow>& windows, bool record) {
  marchShared(windows, record, frame_->index_min, frame_->index_max);
}

void SlopeEstimator::marchShared(const std::vector<SliceWindow>& windows, bool record, int k_lo, int k_hi) {
  const int n = frame_->count();
  const int k_min = frame_->index_min;
  windows_ = windows;
  windows_.resize(size_t(n), SliceWindow{options_.march, options_.decay});
  if (shared_ids_.size() < size_t(n)) shared_ids_.resize(size_t(n));
  for (int q = 0; q < n; ++q) shared_ids_[size_t(q)].clear();
  const double ws = frame_->slice_width;
  // Per slice, what the tests and sums below read, formed once per step with the frame's own
  // expressions (so the same values): the mid-plane s and the march for the slice tests, and
  // the sums' record (mid origin, strip bounds, window, accumulator).
  mid_s_.resize(size_t(n));
  march_.resize(size_t(n));
  slice_sums_.resize(size_t(n));
  const double half = 0.5 * ws;
  for (int q = 0; q < n; ++q) {
    const SliceWindow& window = windows_[size_t(q)];
    mid_s_[size_t(q)] = frame_->midS(k_min + q);
    march_[size_t(q)] = window.march;
    SliceSums& sums = slice_sums_[size_t(q)];
    sums.mid_origin = frame_->midOrigin(k_min + q);
    sums.strip_lo = mid_s_[size_t(q)] - half;  // edgeWeightAt's bounds of the slice's width
    sums.strip_hi = mid_s_[size_t(q)] + half;
    sums.march = window.march;
    sums.fade = window.fade;
    sums.decay = window.decay;
    sums.base_cos = window.base_cos;
    sums.base_sin = window.base_sin;
    sums.base_c = window.base_c;
    sums.base_limit = window.baseLimit();
    sums.acc = LineAccumulator{};
  }
  // Whether any window has a base (the fixed window has none): otherwise the sums skip the
  // sample's t and the base tests.
  const bool bases = std::any_of(windows_.begin(), windows_.end(),
                                 [](const SliceWindow& w) { return w.base_c > -std::numeric_limits<double>::infinity(); });
  const double inv_ws = 1.0 / ws, hw_ws = half_window_ * inv_ws;
  // The slice tests read through local pointers: the arrays do not change during the march,
  // and the compiler cannot tell that the sums' stores leave the vectors' own pointers alone.
  const double* const mid_s = mid_s_.data();
  const double* const march = march_.data();
  // The slices whose strip holds s and whose march reaches `distance`: calls f(k) for each.
  // f returns true to stop at that slice (wanted() needs only the first).
  auto forSlices = [&](double s, double distance, auto&& f) {
    // Candidates: |s - (k + 1/2) w_s| < half window means x - hw / w_s < k < x + hw / w_s,
    // x = s / w_s - 1/2, so ceil and floor of those bounds. The bounds are formed with a
    // product by 1 / w_s (no division), off by a few ulps of |x| (as is the exact test's
    // difference, in units of w_s: under 10^-14 |x| together), and widened by 1e-9 + 10^-14 |x|,
    // which covers both: the candidates hold every k that passes (the exact test below
    // decides, as before), two or three of them rather than the four of floor and ceil.
    const double x = s * inv_ws - 0.5;
    const double slack = 1e-9 + 1e-14 * std::abs(x);
    const int k0 = std::max(k_lo, ceilInt(x - hw_ws - slack));
    const int k1 = std::min(k_hi, floorInt(x + hw_ws + slack));
    for (int k = k0; k <= k1; ++k) {
      const size_t q = size_t(k - k_min);
      if (std::abs(s - mid_s[q]) < half_window_ && distance <= march[q] && f(k)) return;
    }
  };
  // Asked for every neighbour probe (up to 6 per visited cell, 18 for strips under 0.41 dx): computed once per cell and
  // step (touch() clears the bits). The slice whose own width [k w_s, (k + 1) w_s) holds s (to round-off) is tested first: the
  // strips reach past the slice's width, so its strip holds the cell whenever any does, and
  // wanted() then needs one test, whose branch a marched cell almost always takes. Only when it
  // fails (the cell beyond that slice's march, or outside the lane) are the candidates tested.
  // Whether some slice holds the cell does not depend on the order of the tests: the same bit.
  auto wanted = [&](Cell& c) {
    if (!(c.flags & kWantedKnown)) {
      bool any = false;
      const int kc = floorInt(c.s * inv_ws);
      if (kc >= k_lo && kc <= k_hi) {
        const size_t q = size_t(kc - k_min);
        any = std::abs(c.s - mid_s[q]) < half_window_ && c.distance <= march[q];
      }
      if (!any) forSlices(c.s, c.distance, [&](int) { return any = true; });
      c.flags |= kWantedKnown | (any ? kWanted : 0);
    }
    return (c.flags & kWanted) != 0;
  };
  SliceSums* const slice_sums = slice_sums_.data();
  const Vec3 h_axis = frame_->h_axis, up_axis = frame_->up;
  const double dx = grid_->dx();
  const int visit = visit_counter_++;
  queue_.clear();
  for (int id : seeds_) {
    Cell& c = cell(id);
    if (c.visit == visit || !wanted(c)) continue;
    c.visit = visit;
    queue_.push_back(id);
  }
  for (size_t head = 0; head < queue_.size(); ++head) {
    const int id = queue_[head];
    const Cell& c = cell(id);  // cells never move (their pages own them)
    if (c.flags & kSampleable) {
      // The cell's sample: stored (samples_, sample()) only when the ids are recorded; the
      // march visits each cell once, so nothing else reads it again this step.
      const int sid = record ? sampleOf(id) : -1;
      const Slot& smp = record ? slots_[size_t(cell(id).slot)] : slotOf(id);
      const Vec2 normal(smp.normal.dot(frame_->h_axis), smp.normal.dot(frame_->up));
      const double facing = facingWeight(normal.y());
      const double sample_distance = frame_->planeDistance(smp.position);
      const double dist = std::max(0.0, sample_distance);
      const double sample_t = bases ? frame_->lineCoordinate(smp.position) : 0.0;
      const double cs = c.s, cd = c.distance;
      // One exp() per run of slices with one decay: the fixed window's slices share it; the
      // wedge window's decays differ from slice to slice, and the experiments take an exp()
      // for 92-98 % of their sums (counted, 2026-12-23).
      double last_decay = -1.0, w = 0.0;
      // edgeWeightAt()'s factors, formed as it forms them: those of the cell once, those of
      // the slice from its SliceSums (one cache line or two per slice, read through a local
      // pointer: the sums' stores cannot move it).
      const double ramp = nearRamp(cd);
      const double cell_lo = cs - 0.5 * dx, cell_hi = cs + 0.5 * dx;
      const Vec3 position = smp.position;
      forSlices(cs, cd, [&](int k) {
        SliceSums& sums = slice_sums[k - k_min];
        // Below the wedge's base: not summed, as in estimate() (SliceWindow::base_c).
        const double base = bases ? sums.base_cos * sample_distance + sums.base_sin * sample_t
                                  : std::numeric_limits<double>::infinity();
        if (bases && !(base >= sums.base_limit)) return false;
        // The slice's (h, u) coordinates about its mid origin, formed as estimate() does.
        const Vec3 r = position - sums.mid_origin;
        if (sums.decay != last_decay) {
          last_decay = sums.decay;
          w = expNoErrno(-dist / sums.decay);  // std::exp's value (core/exp_no_errno.h)
        }
        const double lo = std::max(cell_lo, sums.strip_lo), hi = std::min(cell_hi, sums.strip_hi);
        const double strip = std::max(0.0, hi - lo) / dx;  // the cell's share of the strip
        double far = 1.0;
        if (sums.fade > 0.0) {
          far = std::clamp((sums.march - cd) / sums.fade, 0.0, 1.0);
          if (base < sums.base_c) far *= (base - sums.base_limit) / sums.fade;
        }
        accumulate(sums.acc, Vec2(r.dot(h_axis), r.dot(up_axis)), normal, w * facing * (ramp * far * strip), w);
        if (record) shared_ids_[size_t(k - k_min)].push_back(sid);
        return false;
      });
      if (facing == 0.0) continue;  // an underside: the march does not go on through it
    }
    // A cell of the carved face: too near the tool plane to be sampled, its surface facing
    // the tool.
    const bool face = !(c.flags & kSampleable) && faces_tool_[c.mask];
    forEachNeighbour(id, [&](int nid, Cell& nc, int code) __attribute__((always_inline)) {
      if (nc.visit == visit || !(nc.flags & kMarchable) || !wanted(nc)) return;
      if (face && !(nc.flags & kSampleable) && descends_[size_t(code)]) return;  // not down the face
      nc.visit = visit;
      queue_.push_back(nid);
    });
  }
}

SlopeLine SlopeEstimator::line(int index) const {
  return fitSlopeLine(slice_sums_[size_t(index - frame_->index_min)].acc);
}

}  // namespace terracut
