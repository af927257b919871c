// Carving (paper, "Modeling Terrain Deformations", Eq. 5-6; docs/model.md section 2, steps 2-4).
//
// One call carves the volume swept by the tool between two poses:
//  1. Sub-steps. The pose is interpolated (position lerp, rotation slerp) at u = s / n,
//     s = 0..n. A local point c moves at most (theta |c| + |dp|) along the whole path (theta
//     the rotation angle, dp the translation), so with r = the largest |corner| of the local
//     bounds, n = ceil((theta r + |dp|) / limit) keeps every tool point within `limit` of
//     its position at the neighbouring sub-step. limit = min(max_substep_fraction dx,
//     thinnest local extent / 2): the second bound keeps a tool thinner than a sub-step
//     from stepping over a vertex (every vertex the tool sweeps is then strictly inside the
//     tool, by at least a quarter of its thickness, at some sub-step).
//     With CarveOptions::start_carved the start pose (s = 0, the previous step's end) is not
//     evaluated again: the previous call made f_s >= -f_t there already.
//  2. CSG (Eq. 6). f_s <- max(f_s, -f_t) for all sub-steps at once: max over s of -f_t,s is
//     the same as applying the sub-steps in sequence, and each vertex is read and written
//     once. The sub-step that "last changed" a vertex in sequential order is the first one
//     reaching the largest -f_t; its closest tool point is s_t.
//     Only vertices with f_s < dx and f_t < dx can change (f_s >= dx: -f_t <= dx; f_t >= dx:
//     -f_t <= -dx <= f_s). Box tools are scan-converted: per grid column, the vertical line
//     is clipped against the box grown by dx (three slabs in local coordinates) at every
//     sub-step; uniform-air blocks are skipped whole, and so is a run of columns within one
//     block column whose tool range starts above its highest block that is not uniform air
//     at every sub-step (a lower bound from the run's two end columns, before any clipping).
//  3. Re-distancing (see redistance() below), then dV = V(f_start) - V(f_final) per vertex.
// With CarveOptions::lanes on two threads, each of two lanes carves, re-distances and samples
// its own whole block columns (carveInLanes), and the block versions, the samples' list and
// their volume sum follow in the order of a single pass, so the grid and the result are the
// same bit for bit as from one lane (tests/levelset/test_carve.cpp; docs/performance.md,
// "The carve in two lanes of block columns"). An earlier two-lane form, whose lanes only
// read and whose caller wrote everything, was slower than one lane in the step loop.
#include "levelset/carve.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/error.h"
#include "core/int_round.h"
#include "core/lanes.h"
#include "levelset/carve_detail.h"

namespace terracut {

namespace {

constexpr int kB = SparseGrid::kBlock;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct SubPose {
  Pose pose;
  Mat3 rt;  ///< world -> local rotation
  Mat3 r;   ///< local -> world rotation (rt transposed: cheaper per point than the quaternion)
};

// A vertex the tool came within dx of (some f_t < dx) while it held soil or thin air.
struct Touched {
  int i, j, k;
  float f_start;   ///< value before this step [m]
  float f_now;     ///< value after the CSG, then after the re-distancing [m]
  int16_t sub;     ///< sub-step with the smallest f_t (s_t comes from it)
  bool inside;     ///< f_t < 0 at some sub-step
  bool changed;    ///< value changed by the CSG or the re-distancing
};

/// First / last vertex index along axis a at or inside world coordinate w (clamped to the grid).
// Clamped as doubles before the conversion: a tool extent of more than 2^31 cells (a plate
// 3e8 m long at dx 0.1, which the scene's 1e12 bound on numbers allows) overflowed int (undefined
// behaviour; in practice an empty range, so the tool carved nothing).
int lowIndex(const SparseGrid& g, double w, int a) {
  return int(std::clamp(std::ceil((w - g.origin()[a]) / g.dx() - 1e-9), 0.0, double(g.dims()[a])));
}
int highIndex(const SparseGrid& g, double w, int a) {
  return int(std::clamp(std::floor((w - g.origin()[a]) / g.dx() + 1e-9), -1e9, double(g.dims()[a] - 1)));
}

int substepCount(const ToolShape& tool, const Pose& from, const Pose& to, double dx,
                 const CarveOptions& options) {
  if (!(options.max_substep_fraction > 0.0) || !std::isfinite(options.max_substep_fraction))
    throw Error("carve: max_substep_fraction must be positive, got " +
                std::to_string(options.max_substep_fraction));
  const Aabb b = tool.localBounds();
  double r = 0.0;
  for (int c = 0; c < 8; ++c) r = std::max(r, b.corner(c).norm());
  const double dot = std::min(1.0, std::abs(from.rotation.normalized().dot(to.rotation.normalized())));
  const double theta = 2.0 * std::acos(dot);  // rotation angle between the poses [rad]
  const double path = theta * r + (to.position - from.position).norm();
  const double thinnest = tool.thinnest();  // a mesh's walls, not its box
  const double limit = std::min(options.max_substep_fraction * dx, 0.5 * thinnest);
  if (!(limit > 0.0)) throw Error("carve: the tool has an empty local bounding box");
  const double n = std::ceil(path / limit);
  // Touched::sub holds a sub-step's index in 16 bits: more sub-steps would wrap it (a plate
  // 2.5e-7 m thin moving 1 cm needed 40,000 and read past the sub-step poses).
  constexpr double kMaxSubsteps = double(std::numeric_limits<int16_t>::max());
  if (!std::isfinite(n) || n > kMaxSubsteps) {
    // Name what sets the sub-step: a tool a micrometre thin needs as many as one moving far.
    char text[320];
    std::snprintf(text, sizeof text,
                  "carve: the tool moves %.6g m in one step, more than 32767 sub-steps of %.3g m (the "
                  "smaller of %.3g dx and half the tool's thinnest wall, %.3g m): shorten dt, or "
                  "thicken the tool",
                  path, limit, options.max_substep_fraction, thinnest);
    throw Error(text);
  }
  return std::max(1, int(n));
}

// Clip the vertical grid line b + k c (local coordinates, k the vertex index) against a local
// box [lo, hi]: returns the k range (possibly empty: klo > khi). inv_c = 1 / c per axis, 0
// where the line is parallel to the slab.
void clipColumn(const Vec3& b, const Vec3& inv_c, const Vec3& lo, const Vec3& hi, int& klo, int& khi) {
  double t0 = -1e300, t1 = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (inv_c[a] == 0.0) {
      if (b[a] < lo[a] || b[a] > hi[a]) { klo = 1; khi = 0; return; }
      continue;
    }
    double ta = (lo[a] - b[a]) * inv_c[a], tb = (hi[a] - b[a]) * inv_c[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t1 < -1e9 || t0 > 1e9) { klo = 1; khi = 0; return; }
  // Clamped first: a line nearly parallel to a slab gives |t| far beyond any grid index.
  klo = ceilInt(std::max(t0, -1e9));
  khi = floorInt(std::min(t1, 1e9));
}

// One block's values and the layer of vertices around it, copied into a (kB + 2)^3 array
// (x fastest) for the re-distancing's 26-neighbourhoods: one copy per block, about 100 rows
// of kB + 2 values, instead of a block lookup per neighbour value (a 3x3x3 neighbourhood
// crosses into a neighbour block for 58 % of the vertices at kB = 8). A uniform or missing
// block reads as its uniform value (+dx outside the grid); the copy beyond the grid's last
// vertex is never read (the re-distancing reads it only for vertices off the grid's
// boundary, whose neighbours are all grid vertices).
class BlockHalo {
 public:
  static constexpr int kH = kB + 2;
  void fill(const SparseGrid& g, int bi, int bj, int bk) {
    const float fdx = float(g.dx());
    thread_local std::array<float, kB * kB * kB> air, soil;
    if (air[0] != fdx) {
      air.fill(fdx);
      soil.fill(-fdx);
    }
    const Vec3i& bd = g.blockDims();
    std::array<const float*, 27> ptr;
    for (int id = 0; id < 27; ++id) {
      const int x = bi + id % 3 - 1, y = bj + (id / 3) % 3 - 1, z = bk + id / 9 - 1;
      const float* p = air.data();
      if (x >= 0 && y >= 0 && z >= 0 && x < bd.x() && y < bd.y() && z < bd.z()) {
        p = g.blockData(x, y, z);
        if (!p) p = g.blockState(x, y, z) == SparseGrid::BlockState::Soil ? soil.data() : air.data();
      }
      ptr[size_t(id)] = p;
    }
    // Halo index h in 0..kB + 1 along an axis: block column 0 (h = 0: the last layer of the
    // lower neighbour), 1 (local h - 1) or 2 (h = kB + 1: the first layer of the upper one).
    const auto column = [](int h) { return h == 0 ? 0 : (h == kH - 1 ? 2 : 1); };
    const auto local = [](int h) { return h == 0 ? kB - 1 : (h == kH - 1 ? 0 : h - 1); };
    float* d = v_.data();
    for (int hz = 0; hz < kH; ++hz) {
      const int cz = column(hz), lz = local(hz);
      for (int hy = 0; hy < kH; ++hy, d += kH) {
        const int cy = column(hy), ly = local(hy);
        const int base = (cz * 3 + cy) * 3, off = (lz * kB + ly) * kB;
        d[0] = ptr[size_t(base)][off + kB - 1];
        std::memcpy(d + 1, ptr[size_t(base + 1)] + off, sizeof(float) * kB);
        d[kH - 1] = ptr[size_t(base + 2)][off];
      }
    }
  }
  /// The copy of local vertex (li, lj, lk), each in [0, kB - 1]; its neighbours are at the
  /// offsets (dk kH + dj) kH + di.
  const float* at(int li, int lj, int lk) const { return &v_[size_t(((lk + 1) * kH + (lj + 1)) * kH + (li + 1))]; }

 private:
  std::array<float, size_t(kH * kH * kH)> v_;
};

/// Which vertices of the swept box (grown by one vertex) the CSG changed this call: stamps
/// instead of flags, so that no call clears the box (160 kB for the 5 m plate at dx = 0.05).
struct ChangeMap {
  std::vector<uint16_t> stamp;
  uint16_t now = 0;
  void reset(size_t n) {
    if (stamp.size() < n) stamp.resize(n, 0);
    if (++now == 0) {  // wrapped: old stamps could equal the new one
      std::fill(stamp.begin(), stamp.end(), uint16_t(0));
      now = 1;
    }
  }
  void mark(size_t i) { stamp[i] = now; }
  /// Any of the three entries from i on marked.
  bool anyOf3(size_t i) const { return stamp[i] == now || stamp[i + 1] == now || stamp[i + 2] == now; }
};

struct Offset { int di, dj, dk; double len; int halo_offset; };  // len in units of dx
std::array<Offset, 26> neighbourOffsets() {
  std::array<Offset, 26> o{};
  int n = 0;
  for (int dk = -1; dk <= 1; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di)
        if (di || dj || dk) o[n++] = {di, dj, dk, std::sqrt(double(di * di + dj * dj + dk * dk)), (dk * BlockHalo::kH + dj) * BlockHalo::kH + di};
  return o;
}

// Re-distancing of the air side.
//
// After the CSG the soil side is exact: for a soil vertex q the distance to the new surface is
// min(distance to the old surface, distance to the swept tool), and max(f_old, -f_t) is exactly
// minus that. The air side is not: for p in air, max(f_old, -f_t) is only a LOWER bound L on
// its distance to the new soil (the new soil lies outside the old air and outside every tool
// pose). Inside a trench cut by a plate, L is at most half the plate's thickness whereas the
// trench walls may be a full dx away; with the centred estimator V = (1/2 - f/dx) dx^3 such a
// vertex keeps (1/2 - t/(2 dx)) dx^3 of phantom soil (half a cell for a thin plate).
//
// A soil neighbour q gives an UPPER bound: its value is a lower bound on its depth, so the
// ball of radius |f(q)| around q is soil and dist(p, soil) <= |p - q| + f(q) =: U_q. The
// true distance D lies in [L, min_q U_q]. Which end to take?
//  - For a plane surface with exact soil values, U_q = D + |p - q| (1 - cos angle(p - q, n)):
//    exact for the neighbour along the normal (axis-aligned trench bottoms and walls), within
//    0.05 dx to 0.13 dx for an inclined face (the best of 26 directions is within 15-30 deg).
//  - L misses the wall entirely wherever the nearest tool face borders air (the back face of
//    a plate inside its own trench): errors up to dx - t/2, half a cell of volume.
// So the estimate is f = max(L, min(U, dx)): U where it is informative, never below the
// valid lower bound. When no neighbour is soil, every cell around p has non-negative corners,
// so the discrete (trilinear) zero level set lies outside the 2dx cube around p and its
// distance is at least dx: f = dx, the clamp value, which min(U = inf, dx) gives.
// U uses only soil neighbours, whose values this pass never changes, so the result does not
// depend on the visiting order.
//
// Which vertices: the touched air vertices (0 < f < dx) that changed in this step or have a
// neighbour that changed. A vertex none of whose 26 neighbours changed has the same U as in
// the previous step, so recomputing it would only replace an exact old value on an untouched
// inclined surface by the looser U; a vertex whose soil neighbour was carved away (a thin
// plate leaves f ~ t/2 behind its back face, then removes the soil in front) is revisited.
// Scratch of one lane's re-distancing, kept across calls (explicit, not thread_local: with
// one thread both lanes of the two-lane carve run on the caller, one after the other).
struct RedistanceScratch {
  std::vector<int32_t> start, order, sorted, next;
  std::vector<int32_t> raised;  ///< touched indices whose value the pass raised, in bucket order
  std::vector<size_t> raised_bucket;  ///< the bucket (block of the swept region) of each
};

// The pass (steps 1 and 2 below) over `touched`: reads the grid only, raises t.f_now (and
// sets t.changed) of the vertices it re-distances, and lists them in bucket order.
void redistanceCompute(const SparseGrid& grid, std::vector<Touched>& touched, const Vec3i& region_lo,
                       const Vec3i& region_hi, const Vec3i& map_lo, const Vec3i& map_dims,
                       const ChangeMap& changed_map, RedistanceScratch& scratch) {
  static const std::array<Offset, 26> kOff = neighbourOffsets();
  const double dx = grid.dx();
  const float fdx = float(dx);
  const auto mapIndex = [&](int i, int j, int k) {
    return (size_t(k - map_lo.z()) * map_dims.y() + (j - map_lo.y())) * map_dims.x() + (i - map_lo.x());
  };
  // 1. The vertices to revisit, bucketed by block (a counting sort over the blocks of the
  //    swept region, which holds every touched vertex), so that each block's neighbourhood
  //    is copied once (BlockHalo). The result does not depend on the order (see above).
  const Vec3i blo = region_lo / kB, bn = region_hi / kB - blo + Vec3i::Ones();
  const auto bucket = [&](const Touched& t) {
    return (size_t(t.k / kB - blo.z()) * size_t(bn.y()) + size_t(t.j / kB - blo.y())) * size_t(bn.x()) +
           size_t(t.i / kB - blo.x());
  };
  std::vector<int32_t>& start = scratch.start;
  std::vector<int32_t>& order = scratch.order;
  start.assign(size_t(bn.x()) * size_t(bn.y()) * size_t(bn.z()) + 1, 0);
  order.clear();
  scratch.raised.clear();
  scratch.raised_bucket.clear();
  for (size_t n = 0; n < touched.size(); ++n) {
    const Touched& t = touched[n];
    if (!(t.f_now > 0.0f) || !(t.f_now < fdx)) continue;
    // The map spans the visited box grown by one vertex, so every neighbour has an entry.
    bool near_change = t.changed;
    if (!near_change) {
      const size_t c = mapIndex(t.i, t.j, t.k);
      const size_t sy = size_t(map_dims.x()), sz = sy * size_t(map_dims.y());
      for (int dk = -1; dk <= 1 && !near_change; ++dk)
        for (int dj = -1; dj <= 1 && !near_change; ++dj) {
          near_change = changed_map.anyOf3(c + dk * sz + dj * sy - 1);
        }
      if (!near_change) continue;
    }
    ++start[bucket(t) + 1];
    order.push_back(int32_t(n));
  }
  if (order.empty()) return;
  for (size_t b = 1; b < start.size(); ++b) start[b] += start[b - 1];
  std::vector<int32_t>& sorted = scratch.sorted;
  sorted.resize(order.size());
  {
    std::vector<int32_t>& next = scratch.next;
    next.assign(start.begin(), start.end() - 1);
    for (int32_t n : order) sorted[size_t(next[bucket(touched[size_t(n)])]++)] = n;
  }
  // 2. Per block: U = min over the soil neighbours q of |p - q| + f(q), f = max(L, min(U, dx)).
  //    The pass reads the grid only and records the vertices it raised; the values are
  //    written after, block by block in bucket order. No vertex needs a value raised in the
  //    pass: U reads soil values only, and a raised value is air before and after (0 < f < fn).
  //    (In two lanes of blocks, as commit d5ef277 ran it, the pass took 1.3-1.4x as long on two
  //    threads: the helper's half read blocks the caller had just written, and both wrote
  //    into the touched list; docs/performance.md, "Small per-slice loops and the carve's
  //    lanes on two threads".)
  const Vec3i& dims = grid.dims();
  const size_t buckets = start.size() - 1;
  const std::vector<int32_t>& first_of = start;
  const std::vector<int32_t>& by_block = sorted;
  // The 26 neighbours' distances |p - q| [m] and halo offsets as flat arrays: the interior
  // loop below takes its minimum without a branch on the sign of each neighbour (about half
  // of a surface vertex's neighbours are soil, a branch the processor cannot predict); min
  // is exact, so the value is the same.
  std::array<double, 26> len_dx;
  std::array<int, 26> halo_offset;
  for (size_t n = 0; n < kOff.size(); ++n) {
    len_dx[n] = kOff[n].len * dx;
    halo_offset[n] = kOff[n].halo_offset;
  }
  std::vector<int32_t>& raised = scratch.raised;
  {
    BlockHalo halo;
    for (size_t b = 0; b < buckets; ++b) {
      if (first_of[b] == first_of[b + 1]) continue;
      const Touched& first = touched[size_t(by_block[size_t(first_of[b])])];
      const int bi = first.i / kB, bj = first.j / kB, bk = first.k / kB;
      halo.fill(grid, bi, bj, bk);
      for (int32_t m = first_of[b]; m < first_of[b + 1]; ++m) {
        Touched& t = touched[size_t(by_block[size_t(m)])];
        const float f = t.f_now;
        const int li = t.i - bi * kB, lj = t.j - bj * kB, lk = t.k - bk * kB;
        double u = kInf;
        if (t.i > 0 && t.j > 0 && t.k > 0 && t.i + 1 < dims.x() && t.j + 1 < dims.y() && t.k + 1 < dims.z()) {
          const float* p = halo.at(li, lj, lk);
#if defined(__SSE2__)
          // Two neighbours at a time: len + fq where the neighbour is soil, else +inf,
          // selected with the comparison's mask.
          const __m128d zero = _mm_setzero_pd(), inf = _mm_set1_pd(kInf);
          __m128d um = inf;
          for (size_t n = 0; n < 26; n += 2) {
            const __m128d fq = _mm_set_pd(double(p[halo_offset[n + 1]]), double(p[halo_offset[n]]));
            const __m128d soil = _mm_cmplt_pd(fq, zero);
            const __m128d cand = _mm_add_pd(_mm_loadu_pd(&len_dx[n]), fq);
            um = _mm_min_pd(um, _mm_or_pd(_mm_and_pd(soil, cand), _mm_andnot_pd(soil, inf)));
          }
          u = std::min(_mm_cvtsd_f64(um), _mm_cvtsd_f64(_mm_unpackhi_pd(um, um)));
#else
          for (size_t n = 0; n < 26; ++n) {
            const float fq = p[halo_offset[n]];
            if (fq < 0.0f) u = std::min(u, len_dx[n] + double(fq));
          }
#endif
        } else {
          // On the grid's boundary: the neighbours outside the grid are not terrain.
          for (const Offset& o : kOff) {
            const int i = t.i + o.di, j = t.j + o.dj, k = t.k + o.dk;
            if (!grid.inside(i, j, k)) continue;
            const float fq = grid.get(i, j, k);
            if (fq < 0.0f) u = std::min(u, o.len * dx + double(fq));
          }
        }
        const float fn = float(std::max(double(f), std::min(u, dx)));
        if (fn > f) {
          t.changed = true;
          t.f_now = fn;
          raised.push_back(by_block[size_t(m)]);
          scratch.raised_bucket.push_back(b);
        }
      }
    }
  }
}

// The pass's writes: the list follows the bucket order, so blocks come one after another.
// Each block's version is bumped once, after its values, when `bump` (the two-lane carve
// bumps them itself, from redistanceBumps).
void redistanceWrite(SparseGrid& grid, const std::vector<Touched>& touched, const RedistanceScratch& scratch,
                     bool bump) {
  float* data = nullptr;
  Vec3i block(-1, -1, -1);
  for (const int32_t n : scratch.raised) {
    const Touched& t = touched[size_t(n)];
    const Vec3i b(t.i / kB, t.j / kB, t.k / kB);
    if (b != block) {
      if (data && bump) grid.touchBlock(block.x(), block.y(), block.z());
      block = b;
      data = grid.denseBlock(b.x(), b.y(), b.z());  // dense already: 0 < f < dx
    }
    data[((t.k - b.z() * kB) * kB + (t.j - b.y() * kB)) * kB + (t.i - b.x() * kB)] = t.f_now;
  }
  if (data && bump) grid.touchBlock(block.x(), block.y(), block.z());
}

// The blocks redistanceWrite bumps, with their buckets, in its order.
void redistanceBumps(const std::vector<Touched>& touched, const RedistanceScratch& scratch,
                     std::vector<std::pair<size_t, Vec3i>>& bumps) {
  bumps.clear();
  for (size_t r = 0; r < scratch.raised.size(); ++r) {
    const Touched& t = touched[size_t(scratch.raised[r])];
    const Vec3i b(t.i / kB, t.j / kB, t.k / kB);
    if (bumps.empty() || bumps.back().second != b) bumps.emplace_back(scratch.raised_bucket[r], b);
  }
}

void redistance(SparseGrid& grid, std::vector<Touched>& touched, const Vec3i& region_lo, const Vec3i& region_hi,
                const Vec3i& map_lo, const Vec3i& map_dims, const ChangeMap& changed_map) {
  thread_local RedistanceScratch scratch;
  redistanceCompute(grid, touched, region_lo, region_hi, map_lo, map_dims, changed_map, scratch);
  redistanceWrite(grid, touched, scratch, true);
}

}  // namespace

namespace {

/// The step's sub-step poses and the region they can change (carve() step 1).
struct SweptRegion {
  std::vector<SubPose> sub;      ///< poses u = s / n, s = first..n
  std::vector<Aabb> sub_world;   ///< per pose: world box of the tool's local box grown by dx
  Vec3 glo, ghi;                 ///< the local box grown by dx
  Vec3i ilo, ihi;                ///< vertex index box of all poses (empty when ilo > ihi)
};

SweptRegion sweptRegion(const SparseGrid& grid, const ToolShape& tool, const Pose& from, const Pose& to,
                        int n, bool start_carved) {
  const double dx = grid.dx();
  SweptRegion r;
  // Poses u = s / n, s = first..n; the start pose (s = 0) is skipped when it is carved already.
  const int first = start_carved ? 1 : 0;
  r.sub.resize(size_t(n + 1 - first));
  for (int s = first; s <= n; ++s) {
    const double u = double(s) / n;
    SubPose& sp = r.sub[size_t(s - first)];
    sp.pose.position = (1.0 - u) * from.position + u * to.position;
    sp.pose.rotation = from.rotation.normalized().slerp(u, to.rotation.normalized()).normalized();
    sp.r = sp.pose.rotation.toRotationMatrix();
    sp.rt = sp.r.transpose();
  }
  // Local box grown by dx: outside it f_t >= dx and nothing changes.
  const Aabb lb = tool.localBounds();
  r.glo = lb.lo - Vec3::Constant(dx);
  r.ghi = lb.hi + Vec3::Constant(dx);
  r.sub_world.resize(r.sub.size());
  Aabb world;
  for (size_t s = 0; s < r.sub.size(); ++s) {
    for (int c = 0; c < 8; ++c) {
      const Vec3 p(c & 1 ? r.ghi.x() : r.glo.x(), c & 2 ? r.ghi.y() : r.glo.y(), c & 4 ? r.ghi.z() : r.glo.z());
      r.sub_world[s].extend(r.sub[s].pose.toWorld(p));
    }
    world.extend(r.sub_world[s].lo);
    world.extend(r.sub_world[s].hi);
  }
  r.ilo = Vec3i(lowIndex(grid, world.lo.x(), 0), lowIndex(grid, world.lo.y(), 1), lowIndex(grid, world.lo.z(), 2));
  r.ihi = Vec3i(highIndex(grid, world.hi.x(), 0), highIndex(grid, world.hi.y(), 1), highIndex(grid, world.hi.z(), 2));
  return r;
}

/// Smallest tool SDF over the sub-steps whose column range holds vertex k [m], and that
/// sub-step (-1: none within dx). base/step: the vertex line k -> base + k step per sub-step.
double nearestSubstep(const ToolShape& tool, bool box, const Aabb& lb, const std::vector<Vec3>& base,
                      const std::vector<Vec3>& step, const std::vector<int>& col_lo,
                      const std::vector<int>& col_hi, int k, double dx, int* best_s) {
  const size_t ns = base.size();
  double best = kInf;
  *best_s = -1;
  if (!box) {
    for (size_t s = 0; s < ns; ++s) {
      if (k < col_lo[s] || k > col_hi[s]) continue;
      const double d = tool.sdf(base[s] + double(k) * step[s], nullptr);
      if (d < best) { best = d; *best_s = int(s); }
    }
    return best;
  }
  // Compare squared outside distances and take one square root at the end.
  double best_in = 0.0, best_out2 = dx * dx;
  int in_s = -1, out_s = -1;
  for (size_t s = 0; s < ns; ++s) {
    if (k < col_lo[s] || k > col_hi[s]) continue;
    const Vec3 p = base[s] + double(k) * step[s];
    const double qx = std::max(lb.lo.x() - p.x(), p.x() - lb.hi.x());
    const double qy = std::max(lb.lo.y() - p.y(), p.y() - lb.hi.y());
    const double qz = std::max(lb.lo.z() - p.z(), p.z() - lb.hi.z());
    const double qm = std::max(qx, std::max(qy, qz));
    if (qm <= 0.0) {
      if (qm < best_in || in_s < 0) { best_in = qm; in_s = int(s); }
    } else if (in_s < 0) {
      const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0), oz = std::max(qz, 0.0);
      const double d2 = ox * ox + oy * oy + oz * oz;
      if (d2 < best_out2) { best_out2 = d2; out_s = int(s); }
    }
  }
  if (in_s >= 0) { *best_s = in_s; return best_in; }
  if (out_s >= 0) { *best_s = out_s; return std::sqrt(best_out2); }
  return best;
}

/// Step 2 (CSG, Eq. 6) over the swept region: every vertex read and written once.
// Step 2 on the columns (i_lo..i_hi) x (j_lo..j_hi) of the swept region: reads the grid only
// (and only those columns' vertices). Appends each vertex the tool came within dx of to
// out.touched, in (i, j, k) order, k fastest, with its value after the CSG (f_now), and the
// end offset of each row i of the region to out.row_end (rows outside i_lo..i_hi are empty).
struct CsgLane {
  std::vector<Touched> touched;
  std::vector<size_t> row_end;  ///< per i - ilo: touched.size() after row i
  long visited = 0;             ///< vertices whose tool SDF was evaluated
};

void csgColumns(const SparseGrid& grid, const ToolShape& tool, const SweptRegion& r, int i_lo, int i_hi, int j_lo,
                int j_hi, CsgLane& out) {
  const double dx = grid.dx();
  const float fdx = float(dx);
  const Vec3& origin = grid.origin();
  const Aabb lb = tool.localBounds();
  const bool box = tool.isBox();
  const size_t ns = r.sub.size();
  out.touched.clear();
  out.row_end.clear();
  out.visited = 0;
  std::vector<int> col_lo(ns), col_hi(ns);
  std::vector<Vec3> base(ns), step(ns), inv_step(ns);
  for (size_t s = 0; s < ns; ++s) {
    step[s] = dx * r.sub[s].rt.col(2);
    for (int a = 0; a < 3; ++a) inv_step[s][a] = std::abs(step[s][a]) < 1e-14 * dx ? 0.0 : 1.0 / step[s][a];
  }
  // The column (i, j)'s local line base: rt (origin + dx (i, j, 0) - position), formed as
  // base00 + i di + j dj (6 multiply-adds instead of a 3x3 product per column and sub-step).
  std::vector<Vec3> base00(ns), di(ns), dj(ns);
  for (size_t s = 0; s < ns; ++s) {
    base00[s] = r.sub[s].rt * (origin - r.sub[s].pose.position);
    di[s] = dx * r.sub[s].rt.col(0);
    dj[s] = dx * r.sub[s].rt.col(1);
  }
  // Per block column (bi, bj) of the region: the highest vertex index of its blocks within
  // ilo.z..ihi.z that are not uniform air (-1: none). The CSG reads only such blocks, so a
  // run of columns whose tool range starts above that vertex at every sub-step appends
  // nothing and is skipped whole (columnsAbove): for a tool reaching high out of the ground
  // (the excavator's 5 m plate) most of the swept region's columns meet the tool in the air.
  const int bk_lo = r.ilo.z() / kB, bk_hi = r.ihi.z() / kB, bj_lo = j_lo / kB;
  std::vector<int> top(size_t(std::max(0, j_hi / kB - bj_lo + 1)), -1);
  int top_bi = -1;
  // For a box tool, a lower bound on the first k of the clipped range (clipColumn) over the
  // columns ja..jb of row i at sub-step s: a slab's entry min(ta, tb) is linear in j (the line's
  // base is), so its least value is at an end, and the clip's entry t0 is at least the largest
  // of them. Slabs the line runs nearly parallel to (|step| < 1e-3 dx: the entries' round-off
  // grows with |inv_step|) are left out, which only lowers the bound; the bound is lowered by
  // 1e-6 + 1e-9 |t| for the round-off of the other slabs (under 1e-9 index units here).
  const auto entryBound = [&](size_t s, int i, int ja, int jb) {
    double t0 = -kInf;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(step[s][a]) < 1e-3 * dx) continue;
      double lo = kInf;
      for (const int j : {ja, jb}) {
        const double b = (base00[s] + double(i) * di[s] + double(j) * dj[s])[a];
        lo = std::min(lo, std::min((r.glo[a] - b) * inv_step[s][a], (r.ghi[a] - b) * inv_step[s][a]));
      }
      t0 = std::max(t0, lo);
    }
    return t0 - (1e-6 + 1e-9 * std::abs(t0));
  };
  const auto columnsAbove = [&](int i, int ja, int jb, int top_k) {
    for (size_t s = 0; s < ns; ++s) {
      if (box) {
        if (!(entryBound(s, i, ja, jb) > double(top_k))) return false;
      } else if (std::max(lowIndex(grid, r.sub_world[s].lo.z(), 2), r.ilo.z()) <= top_k) {
        return false;
      }
    }
    return true;
  };
  for (int i = r.ilo.x(); i <= r.ihi.x(); ++i) {
    if (i < i_lo || i > i_hi) {  // another lane's row: empty here
      out.row_end.push_back(out.touched.size());
      continue;
    }
    const int bi = i / kB, li = i - bi * kB;
    if (bi != top_bi) {
      top_bi = bi;
      for (size_t q = 0; q < top.size(); ++q) {
        top[q] = -1;
        for (int bk = bk_hi; bk >= bk_lo; --bk) {
          if (grid.blockState(bi, bj_lo + int(q), bk) != SparseGrid::BlockState::Air) {
            top[q] = std::min(r.ihi.z(), bk * kB + kB - 1);
            break;
          }
        }
      }
    }
    for (int j = j_lo; j <= j_hi; ++j) {
      const int bj = j / kB, lj = j - bj * kB;
      if (j == j_lo || lj == 0) {
        // The first column of a run within one block column: skip the run when the tool
        // cannot reach down to its non-air blocks.
        const int jend = std::min(j_hi, bj * kB + kB - 1);
        const int top_k = top[size_t(bj - bj_lo)];
        if (top_k < 0 || columnsAbove(i, j, jend, top_k)) {
          j = jend;
          continue;
        }
      }
      const double wx = origin.x() + dx * i, wy = origin.y() + dx * j;  // the column (non-box tools)
      int klo = std::numeric_limits<int>::max(), khi = -1;
      for (size_t s = 0; s < ns; ++s) {
        base[s] = base00[s] + double(i) * di[s] + double(j) * dj[s];
        int a, b;
        if (box) {
          clipColumn(base[s], inv_step[s], r.glo, r.ghi, a, b);
        } else if (wx >= r.sub_world[s].lo.x() && wx <= r.sub_world[s].hi.x() && wy >= r.sub_world[s].lo.y() &&
                   wy <= r.sub_world[s].hi.y()) {
          a = lowIndex(grid, r.sub_world[s].lo.z(), 2);
          b = highIndex(grid, r.sub_world[s].hi.z(), 2);
        } else {
          a = 1; b = 0;
        }
        col_lo[s] = a = std::max(a, r.ilo.z());
        col_hi[s] = b = std::min(b, r.ihi.z());
        if (a <= b) { klo = std::min(klo, a); khi = std::max(khi, b); }
      }
      for (int k = klo; k <= khi;) {
        const int bk = k / kB;
        const int kend = std::min(khi, bk * kB + kB - 1);
        const SparseGrid::BlockState state = grid.blockState(bi, bj, bk);
        if (state == SparseGrid::BlockState::Air) { k = kend + 1; continue; }
        const float* data = grid.blockData(bi, bj, bk);  // null: uniform soil
        for (; k <= kend; ++k) {
          const float f = data ? data[((k - bk * kB) * kB + lj) * kB + li] : -fdx;
          if (f >= fdx) continue;  // air beyond the band: max(dx, -f_t) = dx
          ++out.visited;
          int best_s;
          const double best = nearestSubstep(tool, box, lb, base, step, col_lo, col_hi, k, dx, &best_s);
          if (best_s < 0 || !(best < dx)) continue;
          const float fn = float(std::min(dx, std::max(double(f), -best)));
          const bool changed = fn > f;
          out.touched.push_back({i, j, k, f, changed ? fn : f, int16_t(best_s), best < 0.0, changed});
        }
      }
    }
    out.row_end.push_back(out.touched.size());
  }
}

// The changed values of one column segment touched[from, to) (one column's vertices in one
// block) stored in its block (densified first if it is uniform), and marked changed.
void writeSegment(SparseGrid& grid, const std::vector<Touched>& touched, size_t from, size_t to, bool track_changes,
                  const Vec3i& map_lo, const Vec3i& map_dims, ChangeMap& changed_map) {
  const int bi = touched[from].i / kB, bj = touched[from].j / kB, bk = touched[from].k / kB;
  float* data = grid.denseBlock(bi, bj, bk);
  for (size_t n = from; n < to; ++n) {
    const Touched& t = touched[n];
    if (!t.changed) continue;
    data[((t.k - bk * kB) * kB + (t.j - bj * kB)) * kB + (t.i - bi * kB)] = t.f_now;
    if (track_changes)
      changed_map.mark((size_t(t.k - map_lo.z()) * map_dims.y() + (t.j - map_lo.y())) * map_dims.x() +
                       (t.i - map_lo.x()));
  }
}

// Step 2's writes for the one-lane carve: each changed value stored, and each block's version
// bumped once per column segment that wrote to it. The lane's list becomes `touched`.
void applyCsg(SparseGrid& grid, CsgLane& lane, bool track_changes, const Vec3i& map_lo, const Vec3i& map_dims,
              ChangeMap& changed_map, std::vector<Touched>& touched, CarveResult& result) {
  touched.clear();
  touched.swap(lane.touched);
  result.vertices_visited += lane.visited;
  const size_t n = touched.size();
  for (size_t m = 0; m < n;) {
    const Touched& head = touched[m];
    const int bk = head.k / kB;
    size_t e = m;
    bool any = false;
    while (e < n && touched[e].i == head.i && touched[e].j == head.j && touched[e].k / kB == bk) any |= touched[e++].changed;
    if (any) {
      writeSegment(grid, touched, m, e, track_changes, map_lo, map_dims, changed_map);
      grid.touchBlock(head.i / kB, head.j / kB, bk);
    }
    m = e;
  }
}

// One lane of the two-lane carve (carveInLanes): its columns of the swept region, whole block
// columns, so that no block holds another lane's vertices. Its scratch persists from call to
// call.
struct CarveLane {
  CsgLane csg;                          ///< the lane's touched vertices, (i, j, k) order, with row ends
  /// The blocks of the written column segments, in order, with the count of consecutive
  /// segments of each row in the same block (touchBlock(..., times)).
  std::vector<std::pair<Vec3i, uint32_t>> csg_bumps;
  std::vector<size_t> csg_bump_row_end; ///< per row i - ilo: csg_bumps.size() after it
  std::vector<std::pair<size_t, size_t>> deferred;  ///< segments [from, to) in a block not yet dense
  RedistanceScratch redistance;
  std::vector<std::pair<size_t, Vec3i>> redistance_bumps;  ///< (bucket, block), bucket order
  std::vector<RemovedSample> removed;   ///< the lane's samples, (i, j, k) order
  std::vector<size_t> removed_row_end;  ///< per row: removed.size() after it
  std::vector<double> volumes;          ///< removed[n].volume, compact (the caller sums them in order) [m^3]
  long changed = 0;
};

// Step 2's writes within one lane: the changed values of the lane's column segments (a
// segment: one column's vertices in one block) stored and marked, each written segment's
// block listed for its version bump (carveInLanes bumps them in single-pass order after both
// lanes). A segment in a block that is not dense yet is deferred: densifying allocates from the
// grid's shared storage, so the caller does it between the lanes' passes.
void writeCsgLane(SparseGrid& grid, const SweptRegion& r, bool track_changes, const Vec3i& map_lo,
                  const Vec3i& map_dims, ChangeMap& changed_map, CarveLane& lane) {
  const std::vector<Touched>& touched = lane.csg.touched;
  lane.csg_bumps.clear();
  lane.csg_bump_row_end.clear();
  lane.deferred.clear();
  const int rows = r.ihi.x() - r.ilo.x() + 1;
  size_t m = 0;
  for (int q = 0; q < rows; ++q) {
    const size_t row_end = lane.csg.row_end[size_t(q)];
    while (m < row_end) {
      const Touched& head = touched[m];
      const int bi = head.i / kB, bj = head.j / kB, bk = head.k / kB;
      size_t e = m;
      bool any = false;
      while (e < row_end && touched[e].j == head.j && touched[e].k / kB == bk) any |= touched[e++].changed;
      if (any) {
        const Vec3i block(bi, bj, bk);
        const size_t row_start = q == 0 ? 0 : lane.csg_bump_row_end[size_t(q - 1)];
        if (lane.csg_bumps.size() > row_start && lane.csg_bumps.back().first == block) ++lane.csg_bumps.back().second;
        else lane.csg_bumps.emplace_back(block, 1u);
        if (grid.blockState(bi, bj, bk) != SparseGrid::BlockState::Dense) {
          lane.deferred.emplace_back(m, e);
        } else {
          writeSegment(grid, touched, m, e, track_changes, map_lo, map_dims, changed_map);
        }
      }
      m = e;
    }
    lane.csg_bump_row_end.push_back(lane.csg_bumps.size());
  }
}

/// Step 3's volumes and the samples s_t: dV per changed vertex after the re-distancing, for
/// touched[from, to) (touched is in (i, j, k) order, k fastest), appended to `out`; returns
/// the number of changed vertices.
long collectRemoved(const SparseGrid& grid, const ToolShape& tool, const SweptRegion& r,
                    const std::vector<Touched>& touched, size_t from, size_t to, VolumeEstimator estimator,
                    std::vector<RemovedSample>& out) {
  const double dx = grid.dx();
  const Aabb lb = tool.localBounds();
  const bool box = tool.isBox();
  long changed = 0;
  for (size_t n = from; n < to; ++n) {
    const Touched& t = touched[n];
    if (!t.changed) continue;
    ++changed;
    const double dv = vertexVolume(t.f_start, dx, estimator) - vertexVolume(t.f_now, dx, estimator);
    if (!(dv > 0.0)) continue;
    RemovedSample rs;
    rs.vertex = Vec3i(t.i, t.j, t.k);
    rs.value = t.f_now;  // written to the grid as well (applyCsg, redistance)
    rs.position = grid.position(t.i, t.j, t.k);
    // s_t: the tool's material point closest to the vertex at the sub-step that changed it,
    // carried to the step's end pose (where the cutting model evaluates the tool). Taken at
    // the sub-step pose itself, the points of a tool moving along its face lag behind its
    // edge by up to one sub-step's travel (3.5 mm in experiments/excavator_cut.json's exit,
    // the tip below the edge in every other step).
    const SubPose& sp = r.sub[size_t(t.sub)];
    const SubPose& end = r.sub.back();
    Vec3 closest;
    const Vec3 local = sp.rt * (rs.position - sp.pose.position);
    if (box) detail::boxSdfClosest(lb.lo, lb.hi, local, &closest);
    else tool.sdf(local, &closest);
    rs.tool_point = end.r * closest + end.pose.position;
    rs.volume = dv;
    out.push_back(rs);
  }
  return changed;
}

// Step 3 for one lane's touched list, row by row, with the row ends of its samples.
void collectRemovedLane(const SparseGrid& grid, const ToolShape& tool, const SweptRegion& r, VolumeEstimator estimator,
                        CarveLane& lane) {
  lane.removed.clear();
  lane.removed_row_end.clear();
  lane.changed = 0;
  size_t from = 0;
  for (const size_t to : lane.csg.row_end) {
    lane.changed += collectRemoved(grid, tool, r, lane.csg.touched, from, to, estimator, lane.removed);
    lane.removed_row_end.push_back(lane.removed.size());
    from = to;
  }
  lane.volumes.resize(lane.removed.size());
  for (size_t n = 0; n < lane.removed.size(); ++n) lane.volumes[n] = lane.removed[n].volume;
}

// Where the two lanes of carveInLanes meet: at vertex index `cut` (a multiple of kB) along grid
// axis `axis` (0: x, 1: y); lane 0 takes the indices below the cut when lane0_low.
struct LaneSplit {
  int axis = 1;
  int cut = 0;
  bool lane0_low = true;
};

// The split for CarveOptions::split_normal/split_point: along x or y, whichever the normal is
// nearer, at the block boundary nearest the plane's point, lane 0 on the normal's negative
// side; without a hint (or a plane outside the region's columns), along y at the block
// boundary nearest the region's middle. False when no block boundary lies strictly inside the
// region along the chosen axis (then one lane does it all).
bool chooseSplit(const SparseGrid& grid, const SweptRegion& r, const CarveOptions& options, LaneSplit& split) {
  const Vec3& n = options.split_normal;
  const bool hint = n.allFinite() && options.split_point.allFinite() && n.head<2>().norm() > 0.0;
  split.axis = hint && std::abs(n.x()) > std::abs(n.y()) ? 0 : 1;
  split.lane0_low = !hint || n[split.axis] > 0.0;
  const int a = split.axis, lo = r.ilo[a], hi = r.ihi[a];
  const auto nearestBoundary = [](double index) { return int(std::lround(index / kB)) * kB; };
  split.cut = hint ? nearestBoundary((options.split_point[a] - grid.origin()[a]) / grid.dx()) : lo - 1;
  if (!(split.cut > lo && split.cut <= hi)) split.cut = nearestBoundary(0.5 * double(lo + hi + 1));
  return split.cut > lo && split.cut <= hi;
}

// The carve in two lanes of whole block columns, split along x or y (chooseSplit), each
// lane reading and writing only its own blocks' values, so that the data a lane carves stays in
// its core's cache (the slope march's lanes, split along the tool's width, then read mostly
// what their own core wrote: docs/performance.md, "The carve in two lanes of block columns").
// Three passes, each in both lanes, with the hand-overs between them as barriers:
//  A. CSG and its writes (writeCsgLane); then, on the caller, the deferred segments (their
//     blocks densified in row order).
//  B. Re-distancing's read pass (it reads the other lane's soil values, final after A) and the
//     lane's removed samples (they read only the lane's own touched vertices).
//  C. Re-distancing's writes (B's reads of the other lane's blocks are over).
// Then, on the caller, in the order of a single pass: the block versions (the CSG's per
// segment, row by row, lane 0 before lane 1; the re-distancing's per block in bucket order),
// the samples row by row and their volume sum. Everything equals the one-lane carve bit for
// bit, the change log and the dense slots' order included (tests/levelset/test_carve.cpp).
void carveInLanes(SparseGrid& grid, const ToolShape& tool, const SweptRegion& region, const LaneSplit& split,
                  const CarveOptions& options, const Vec3i& map_lo, const Vec3i& map_dims, ChangeMap& changed_map,
                  CarveLane* lane, Lanes& lanes, CarveResult& result) {
  // Lane l's columns [i_lo, i_hi] x [j_lo, j_hi].
  std::array<std::array<int, 4>, 2> ranges;
  for (int l = 0; l < 2; ++l) {
    ranges[size_t(l)] = {region.ilo.x(), region.ihi.x(), region.ilo.y(), region.ihi.y()};
    const bool low = (l == 0) == split.lane0_low;  // this lane takes the indices below the cut
    ranges[size_t(l)][size_t(2 * split.axis + (low ? 1 : 0))] = low ? split.cut - 1 : split.cut;
  }
  const bool track = options.redistance;
  // Within a row, the single pass takes the lower indices first: lane `first`'s part, then
  // lane `second`'s (with a split along x each row is one lane's).
  const int first = split.lane0_low ? 0 : 1, second = 1 - first;
  const auto passA = [&](int l) {
    const std::array<int, 4>& c = ranges[size_t(l)];
    csgColumns(grid, tool, region, c[0], c[1], c[2], c[3], lane[l].csg);
    writeCsgLane(grid, region, track, map_lo, map_dims, changed_map, lane[l]);
  };
  lanes.run([&] { passA(0); }, [&] { passA(1); });
  // The deferred segments, in the single pass's order (row by row, lane `first`'s part of a
  // row first): densify takes free slots in that order, as the one-lane carve does.
  {
    size_t next[2] = {0, 0};
    const auto rowOf = [&](int l, size_t d) { return lane[l].csg.touched[lane[l].deferred[d].first].i; };
    const auto left = [&](int l) { return next[l] < lane[l].deferred.size(); };
    while (left(0) || left(1)) {
      const int l = !left(first) || (left(second) && rowOf(second, next[second]) < rowOf(first, next[first])) ? second
                                                                                                                : first;
      const auto [from, to] = lane[l].deferred[next[l]++];
      writeSegment(grid, lane[l].csg.touched, from, to, track, map_lo, map_dims, changed_map);  // densifies
    }
  }
  const auto passB = [&](int l) {
    if (track) {
      redistanceCompute(grid, lane[l].csg.touched, region.ilo, region.ihi, map_lo, map_dims, changed_map,
                        lane[l].redistance);
      redistanceBumps(lane[l].csg.touched, lane[l].redistance, lane[l].redistance_bumps);
    }
    collectRemovedLane(grid, tool, region, options.estimator, lane[l]);
  };
  lanes.run([&] { passB(0); }, [&] { passB(1); });
  // Where each lane's samples of each row go in the single pass's order (row by row, lane
  // `first`'s part first). The list keeps its size from the last call where it can: growing it constructs
  // the new entries, which pass C then overwrites.
  const int rows = region.ihi.x() - region.ilo.x() + 1;
  const auto rowRange = [&](int l, int q) {
    const std::vector<size_t>& end = lane[l].removed_row_end;
    return std::pair<size_t, size_t>(q == 0 ? 0 : end[size_t(q - 1)], end[size_t(q)]);
  };
  const size_t total = lane[0].removed.size() + lane[1].removed.size();
  if (result.removed.capacity() < total) result.removed.reserve(std::max(total, 2 * result.removed.capacity()));
  result.removed.resize(total);
  // The versions in single-pass order: the CSG's per row (lane `first`'s segments, then the
  // other's), then the re-distancing's in bucket order (the lanes' lists merged by bucket).
  const auto bumpAll = [&] {
    for (int q = 0; q < rows; ++q)
      for (const int l : {first, second}) {
        const size_t from = q == 0 ? 0 : lane[l].csg_bump_row_end[size_t(q - 1)];
        for (size_t n = from; n < lane[l].csg_bump_row_end[size_t(q)]; ++n) {
          const auto& [b, times] = lane[l].csg_bumps[n];
          grid.touchBlock(b.x(), b.y(), b.z(), times);
        }
      }
    if (!track) return;
    const auto& b0 = lane[0].redistance_bumps;
    const auto& b1 = lane[1].redistance_bumps;
    size_t x = 0, y = 0;
    while (x < b0.size() || y < b1.size()) {
      const bool from_lane0 = y == b1.size() || (x < b0.size() && b0[x].first < b1[y].first);
      const Vec3i& b = from_lane0 ? b0[x++].second : b1[y++].second;
      grid.touchBlock(b.x(), b.y(), b.z());
    }
  };
  // Pass C: the re-distancing's writes and each lane's samples copied to their places; lane 0
  // also bumps the versions (the helper's writes touch no version or log).
  const auto passC = [&](int l) {
    if (track) redistanceWrite(grid, lane[l].csg.touched, lane[l].redistance, false);
    size_t at = 0;
    for (int q = 0; q < rows; ++q) {
      const auto [a0, e0] = rowRange(first, q);
      const auto [a1, e1] = rowRange(second, q);
      const bool is_first = l == first;
      const auto [from, to] = is_first ? std::pair(a0, e0) : std::pair(a1, e1);
      if (!is_first) at += e0 - a0;
      std::copy(lane[l].removed.begin() + std::ptrdiff_t(from), lane[l].removed.begin() + std::ptrdiff_t(to),
                result.removed.begin() + std::ptrdiff_t(at));
      at += is_first ? (e0 - a0) + (e1 - a1) : e1 - a1;
    }
    if (l == 0) bumpAll();
  };
  lanes.run([&] { passC(0); }, [&] { passC(1); });
  // The counts, and the volume in the samples' order.
  for (int l = 0; l < 2; ++l) {
    result.vertices_visited += lane[l].csg.visited;
    result.vertices_changed += lane[l].changed;
  }
  for (int q = 0; q < rows; ++q)
    for (const int l : {first, second}) {
      const auto [from, to] = rowRange(l, q);
      for (size_t n = from; n < to; ++n) result.removed_volume += lane[l].volumes[n];
    }
}

}  // namespace

CarveResult carve(SparseGrid& grid, const ToolShape& tool, const Pose& from, const Pose& to,
                  const CarveOptions& options) {
  CarveResult result;
  carve(grid, tool, from, to, options, result);
  return result;
}

void carve(SparseGrid& grid, const ToolShape& tool, const Pose& from, const Pose& to, const CarveOptions& options,
           CarveResult& result) {
  const int n = substepCount(tool, from, to, grid.dx(), options);
  result.removed_volume = 0.0;
  result.vertices_visited = 0;
  result.vertices_changed = 0;
  result.substeps = n;
  const SweptRegion region = sweptRegion(grid, tool, from, to, n, options.start_carved);
  if ((region.ilo.array() > region.ihi.array()).any()) {
    result.removed.clear();
    return;
  }
  // Changed flags over the visited box grown by one vertex (for the re-distancing).
  const Vec3i map_lo = region.ilo - Vec3i::Ones();
  const Vec3i map_dims = region.ihi - region.ilo + Vec3i::Constant(3);
  // Scratch kept across calls. Named through references below: inside a lambda a
  // thread_local name is the running thread's own object, and lane 1 may run on the helper.
  thread_local ChangeMap changed_map_store;
  thread_local std::vector<Touched> touched_store;
  thread_local CsgLane lane_store[1];
  ChangeMap& changed_map = changed_map_store;
  std::vector<Touched>& touched = touched_store;
  CsgLane* lane_out = lane_store;
  if (options.redistance) changed_map.reset(size_t(map_dims.x()) * map_dims.y() * map_dims.z());
  // One thread: one lane (the same result, without the merges).
  Lanes* const lanes = options.lanes && options.lanes->threads() > 1 ? options.lanes : nullptr;
  // Two lanes of whole block columns (chooseSplit), when a block boundary lies inside the region.
  LaneSplit split;
  if (lanes && chooseSplit(grid, region, options, split)) {
    thread_local CarveLane lane_store[2];
    CarveLane* lane = lane_store;
    carveInLanes(grid, tool, region, split, options, map_lo, map_dims, changed_map, lane, *lanes, result);
    return;
  }
  result.removed.clear();  // keeps its storage
  const int j_lo = region.ilo.y(), j_hi = region.ihi.y();
  csgColumns(grid, tool, region, region.ilo.x(), region.ihi.x(), j_lo, j_hi, lane_out[0]);
  applyCsg(grid, lane_out[0], options.redistance, map_lo, map_dims, changed_map, touched, result);
  if (options.redistance) redistance(grid, touched, region.ilo, region.ihi, map_lo, map_dims, changed_map);
  // Step 3. Grown geometrically: the list is reused from step to step (the in-place carve()),
  // and growing it to each step's exact size reallocated it in most steps of a deepening cut.
  if (result.removed.capacity() < touched.size())
    result.removed.reserve(std::max(touched.size(), 2 * result.removed.capacity()));
  result.vertices_changed += collectRemoved(grid, tool, region, touched, 0, touched.size(), options.estimator, result.removed);
  for (const RemovedSample& rs : result.removed) result.removed_volume += rs.volume;
}

// Plane through P_t by weighted least squares, each s_t weighted by the volume dV its vertex
// lost. Why weights: a plate's P_t also holds the samples of its tip face (the soil under the
// edge) and of its back face (air inside its own trench), which tilt an unweighted fit
// towards the vertical: for the 60 deg, 5 cm plate at dx = 0.05 the unweighted normal is off
// by 3.6 deg at 0.3 m depth and 1.9 deg at 0.5 m; weighted by dV, 1.3 and 0.5 deg, because
// the cutting face removes most of the soil. The width extent is that of all points.
ToolPlaneFit fitToolPlane(const std::vector<RemovedSample>& removed, const Vec3& gravity,
                          const Vec3& reference_normal, const Vec3& reference_width) {
  ToolPlaneFit fit;
  fit.count = int(removed.size());
  if (removed.size() < 3) return fit;
  double wsum = 0.0;
  for (const RemovedSample& r : removed) wsum += std::max(r.volume, 0.0);
  const bool weighted = wsum > 0.0;
  const auto weight = [&](const RemovedSample& r) { return weighted ? std::max(r.volume, 0.0) / wsum : 1.0 / double(removed.size()); };
  Vec3 c = Vec3::Zero();
  for (const RemovedSample& r : removed) c += weight(r) * r.tool_point;
  OuterSum sum;  // the weighted covariance: sum of (w d) d^T
  for (const RemovedSample& r : removed) {
    const Vec3 d = r.tool_point - c;
    sum.add(weight(r) * d, d);
  }
  const Mat3 cov = sum.matrix();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);  // eigenvalues ascending
  const Eigen::Vector3d ev = eig.eigenvalues().cwiseMax(0.0);
  // Spread scale: sqrt of the largest eigenvalue [m]. All points (nearly) coincident: no plane.
  const double spread = std::sqrt(ev(2));
  if (!(spread > 1e-9)) return fit;
  fit.valid = true;
  fit.point = c;
  Vec3 n;
  // Collinear points (a plate touching soil only along its tip edge): the plane through them
  // is undefined, so keep the reference normal (the tool's own front normal). Threshold: the
  // second spread below 1e-6 of the first.
  if (std::sqrt(ev(1)) < 1e-6 * spread) {
    n = reference_normal.normalized();
  } else {
    n = eig.eigenvectors().col(0).normalized();
    if (n.dot(reference_normal) < 0.0) n = -n;
  }
  fit.normal = n;
  Vec3 w = n.cross(gravity);
  if (w.norm() < 1e-6 * gravity.norm()) {
    // n parallel to g (a horizontal tool plane): w is undefined; take the reference width
    // axis projected into the tool plane.
    w = reference_width - reference_width.dot(n) * n;
  }
  if (!(w.norm() > 0.0)) {
    fit.valid = false;
    return fit;
  }
  w.normalize();
  if (w.dot(reference_width) < 0.0) w = -w;
  fit.width_axis = w;
  double lo = kInf, hi = -kInf;
  for (const RemovedSample& r : removed) {
    const double s = (r.tool_point - c).dot(w);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  fit.width_min = lo;
  fit.width_max = hi;
  return fit;
}

}  // namespace terracut
