// Case tables and polygonizeCell(): table sanity per case, exact vertex placement, winding,
// and crack-freedom of the whole table on a random sign field (every ambiguous face occurs).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <vector>

#include "mesh/marching_cubes.h"

using namespace terracut;

namespace {

int tableTriangles(int mask) {
  int n = 0;
  while (n < 5 && detail::kMcTriangles[mask][3 * n] >= 0) ++n;
  return n;
}

// Trilinear interpolation of the 8 corner values at local coordinates u in [0, 1]^3.
double trilinear(const std::array<float, 8>& v, const Vec3& u) {
  double s = 0.0;
  for (int c = 0; c < 8; ++c) {
    const double wx = (c & 1) ? u.x() : 1.0 - u.x();
    const double wy = ((c >> 1) & 1) ? u.y() : 1.0 - u.y();
    const double wz = ((c >> 2) & 1) ? u.z() : 1.0 - u.z();
    s += wx * wy * wz * v[c];
  }
  return s;
}

}  // namespace

TEST_CASE("marching cubes tables: per-case consistency") {
  for (int mask = 0; mask < 256; ++mask) {
    CAPTURE(mask);
    const uint16_t edges = detail::kMcEdgeMask[mask];
    // Edge mask = edges whose corners differ.
    for (int e = 0; e < 12; ++e) {
      const int a = detail::kMcEdgeCorners[e][0], b = detail::kMcEdgeCorners[e][1];
      CHECK(b - a == (1 << (e / 4)));
      CHECK(((edges >> e) & 1) == (((mask >> a) & 1) != ((mask >> b) & 1)));
    }
    const int n = tableTriangles(mask);
    CHECK(n <= 5);
    CHECK(detail::kMcTriangles[mask][15] == -1);
    for (int i = 3 * n; i < 16; ++i) CHECK(detail::kMcTriangles[mask][i] == -1);
    // Every sign-changing edge carries a vertex, and only those.
    uint16_t used = 0;
    for (int i = 0; i < 3 * n; ++i) used = uint16_t(used | (1u << detail::kMcTriangles[mask][i]));
    CHECK(used == edges);
    // Inside a cell, each triangle edge is either a face contour segment (used once) or an
    // interior fan diagonal (used by two triangles, once in each direction).
    std::map<std::pair<int, int>, int> directed;
    for (int t = 0; t < n; ++t)
      for (int k = 0; k < 3; ++k)
        ++directed[{detail::kMcTriangles[mask][3 * t + k], detail::kMcTriangles[mask][3 * t + (k + 1) % 3]}];
    for (const auto& [edge, count] : directed) CHECK(count == 1);
  }
  CHECK(tableTriangles(0) == 0);
  CHECK(tableTriangles(255) == 0);
}

TEST_CASE("polygonizeCell: single soil corner gives the corner triangle, wound towards the air") {
  std::array<float, 8> v;
  v.fill(0.75f);
  v[0] = -0.25f;  // crossing at 1/4 of each edge from corner 0
  std::array<std::array<Vec3, 3>, 5> tri;
  const Vec3 origin(1.0, 2.0, 3.0);
  const double dx = 0.5;
  REQUIRE(polygonizeCell(v, origin, dx, tri) == 1);
  for (int k = 0; k < 3; ++k) {
    const Vec3 u = (tri[0][k] - origin) / dx;
    CHECK(u.minCoeff() == 0.0);
    CHECK(u.maxCoeff() == doctest::Approx(0.25).scale(0).epsilon(1e-12));
    CHECK(u.sum() == doctest::Approx(0.25).scale(0).epsilon(1e-12));
  }
  const Vec3 n = (tri[0][1] - tri[0][0]).cross(tri[0][2] - tri[0][0]);
  CHECK(n.normalized().dot(Vec3(1, 1, 1).normalized()) == doctest::Approx(1.0).scale(0).epsilon(1e-12));
  CHECK(cellMask(v) == 1);
}

TEST_CASE("polygonizeCell: zero counts as air, uniform cells are empty") {
  std::array<float, 8> v;
  std::array<std::array<Vec3, 3>, 5> tri;
  v.fill(0.0f);
  CHECK(cellMask(v) == 0);
  CHECK(polygonizeCell(v, Vec3::Zero(), 1.0, tri) == 0);
  v.fill(-1.0f);
  CHECK(polygonizeCell(v, Vec3::Zero(), 1.0, tri) == 0);
  // Soil corner next to an exact zero: the vertex sits on the zero corner.
  v.fill(1.0f);
  v[0] = -1.0f;
  v[1] = 0.0f;
  REQUIRE(polygonizeCell(v, Vec3::Zero(), 1.0, tri) == 1);
  bool on_corner1 = false;
  for (const Vec3& p : tri[0]) on_corner1 |= (p - Vec3(1, 0, 0)).norm() == 0.0;
  CHECK(on_corner1);
}

TEST_CASE("polygonizeCell: winding agrees with the trilinear gradient in every case") {
  // Corner values +-1 with a small perturbation, so that no triangle centroid lands on a
  // saddle: the triangle normal must point up the gradient (into the air) for every case.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> mag(0.6f, 1.0f);
  int checked = 0;
  for (int mask = 1; mask < 255; ++mask) {
    CAPTURE(mask);
    for (int trial = 0; trial < 4; ++trial) {
      std::array<float, 8> v;
      for (int c = 0; c < 8; ++c) v[c] = ((mask >> c) & 1 ? -1.0f : 1.0f) * mag(rng);
      std::array<std::array<Vec3, 3>, 5> tri;
      const int n = polygonizeCell(v, Vec3::Zero(), 1.0, tri);
      REQUIRE(n == tableTriangles(mask));
      // Sum of area-weighted normals against the gradient sampled at each triangle centroid.
      double agree = 0.0, total = 0.0;
      for (int t = 0; t < n; ++t) {
        const Vec3 an = 0.5 * (tri[t][1] - tri[t][0]).cross(tri[t][2] - tri[t][0]);
        const Vec3 c = (tri[t][0] + tri[t][1] + tri[t][2]) / 3.0;
        Vec3 g;
        const double h = 1e-4;
        for (int a = 0; a < 3; ++a) {
          Vec3 e = Vec3::Zero();
          e[a] = h;
          g[a] = (trilinear(v, c + e) - trilinear(v, c - e)) / (2 * h);
        }
        agree += an.dot(g);
        total += an.norm() * g.norm();
      }
      CHECK(agree > 0.5 * total);
      ++checked;
    }
  }
  CHECK(checked == 254 * 4);
}

TEST_CASE("polygonizeCell: checkerboard cell separates the soil corners") {
  std::array<float, 8> v;
  for (int c = 0; c < 8; ++c) {
    const int parity = (c & 1) ^ ((c >> 1) & 1) ^ ((c >> 2) & 1);
    v[c] = parity ? 1.0f : -1.0f;  // soil at corners 0, 3, 5, 6
  }
  std::array<std::array<Vec3, 3>, 5> tri;
  REQUIRE(polygonizeCell(v, Vec3::Zero(), 1.0, tri) == 4);
  for (int t = 0; t < 4; ++t) {
    // Each triangle cuts off one soil corner: its vertices are the three edge midpoints
    // around that corner, at distance 0.5 from it.
    const Vec3 c = (tri[t][0] + tri[t][1] + tri[t][2]) / 3.0;
    const Vec3 nearest(std::round(c.x()), std::round(c.y()), std::round(c.z()));
    CHECK(v[int(nearest.x()) + 2 * int(nearest.y()) + 4 * int(nearest.z())] < 0.0f);
    for (const Vec3& p : tri[t]) CHECK((p - nearest).norm() == doctest::Approx(0.5).scale(0));
  }
}

TEST_CASE("polygonizeCell: a random sign field gives a closed, consistently oriented surface") {
  // Random values on a 12^3 vertex lattice whose boundary layer is air: the triangles of all
  // cells, welded by position, must form a closed oriented 2-manifold (each directed edge
  // exactly once, its reverse exactly once), whatever the ambiguous faces. dx = 1 and origins
  // at integers keep the positions computed by neighbouring cells identical up to rounding,
  // so welding quantises at 1e-6 (distinct vertices are at least 0.02 apart).
  constexpr int N = 12;
  std::mt19937 rng(12345);
  std::uniform_real_distribution<float> u(0.05f, 1.0f);
  std::bernoulli_distribution soil(0.45);
  std::vector<float> f(N * N * N);
  auto at = [&](int i, int j, int k) -> float& { return f[(k * N + j) * N + i]; };
  for (int k = 0; k < N; ++k)
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i) {
        const bool border = i == 0 || j == 0 || k == 0 || i == N - 1 || j == N - 1 || k == N - 1;
        at(i, j, k) = (!border && soil(rng)) ? -u(rng) : u(rng);
      }
  std::map<std::array<int64_t, 3>, int> ids;
  std::vector<Vec3> pos;
  std::map<std::pair<int, int>, int> directed;
  int triangles = 0, ambiguous_faces = 0;
  double volume = 0.0;
  auto id = [&](const Vec3& p) {
    std::array<int64_t, 3> key;
    for (int a = 0; a < 3; ++a) key[a] = std::llround(p[a] * 1e6);
    const auto [it, fresh] = ids.emplace(key, int(pos.size()));
    if (fresh) pos.push_back(p);
    return it->second;
  };
  for (int k = 0; k + 1 < N; ++k)
    for (int j = 0; j + 1 < N; ++j)
      for (int i = 0; i + 1 < N; ++i) {
        std::array<float, 8> v;
        for (int c = 0; c < 8; ++c) v[c] = at(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
        const int m = cellMask(v);
        // Ambiguous bottom faces (soil on one diagonal only), to show the test covers them.
        const int bottom = m & 15;
        ambiguous_faces += bottom == 0b1001 || bottom == 0b0110;
        std::array<std::array<Vec3, 3>, 5> tri;
        const int n = polygonizeCell(v, Vec3(i, j, k), 1.0, tri);
        for (int t = 0; t < n; ++t) {
          const int a = id(tri[t][0]), b = id(tri[t][1]), c = id(tri[t][2]);
          ++directed[{a, b}];
          ++directed[{b, c}];
          ++directed[{c, a}];
          volume += tri[t][0].dot(tri[t][1].cross(tri[t][2])) / 6.0;
          ++triangles;
        }
      }
  CHECK(triangles > 1000);
  CHECK(ambiguous_faces > 50);
  int bad = 0;
  for (const auto& [e, count] : directed) {
    const auto rev = directed.find({e.second, e.first});
    if (count != 1 || rev == directed.end() || rev->second != 1) ++bad;
  }
  CHECK(bad == 0);
  // Oriented outwards from the soil: the enclosed (soil) volume is positive and lies inside
  // the open box (0, N - 1)^3 that holds every crossing.
  CHECK(volume > 0.0);
  CHECK(volume < double((N - 1) * (N - 1) * (N - 1)));
}

TEST_CASE("cellMask: bit c set exactly when corner c is below zero, for all 256 masks, -0 and NaN are air") {
  for (int mask = 0; mask < 256; ++mask) {
    std::array<float, 8> v;
    for (int c = 0; c < 8; ++c) v[size_t(c)] = (mask >> c) & 1 ? -0.25f * float(c + 1) : 0.125f * float(c);
    CHECK(cellMask(v) == mask);
    // Corners at +0, -0 or NaN instead of the positive values: still air.
    for (float air : {0.0f, -0.0f, std::numeric_limits<float>::quiet_NaN()}) {
      std::array<float, 8> w = v;
      for (int c = 0; c < 8; ++c) {
        if (!((mask >> c) & 1)) w[size_t(c)] = air;
      }
      CHECK(cellMask(w) == mask);
    }
  }
}

// The cube's 48 symmetries as maps of local coordinates: a permutation of the axes, then a
// reflection of each (x -> 1 - x) as the sign bits say.
namespace {
struct CubeSymmetry {
  std::array<int, 3> perm;  // new axis a takes old axis perm[a]
  int flips;                // bit a: new axis a reflected
  Vec3 apply(const Vec3& u) const {
    Vec3 r;
    for (int a = 0; a < 3; ++a) r[a] = (flips >> a) & 1 ? 1.0 - u[perm[a]] : u[perm[a]];
    return r;
  }
  // Corner values seen after the symmetry: new corner c is the old corner mapped onto it.
  std::array<float, 8> applyCorners(const std::array<float, 8>& v) const {
    std::array<float, 8> out{};
    for (int c = 0; c < 8; ++c) {
      const Vec3 nc((c & 1), (c >> 1) & 1, (c >> 2) & 1);
      // The old corner o with apply(o) = nc.
      Vec3 o;
      for (int a = 0; a < 3; ++a) o[perm[a]] = (flips >> a) & 1 ? 1.0 - nc[a] : nc[a];
      out[size_t(c)] = v[size_t(int(o.x()) | (int(o.y()) << 1) | (int(o.z()) << 2))];
    }
    return out;
  }
};
std::vector<CubeSymmetry> cubeSymmetries() {
  std::vector<CubeSymmetry> g;
  std::array<int, 3> p{0, 1, 2};
  do {
    for (int f = 0; f < 8; ++f) g.push_back(CubeSymmetry{p, f});
  } while (std::next_permutation(p.begin(), p.end()));
  return g;
}
}  // namespace

TEST_CASE("cellSurfacePoint: the mean of the edge crossings, the same point under every one of the cube's 48 symmetries") {
  // A scene rotated by 90 deg about z or mirrored across a grid plane must give the rotated or
  // mirrored slope samples (docs/slope_estimation.md section 2, "The sample of a cell"). The
  // mean of the triangles' centroids, the sample before, depends on how the case table splits
  // a cell's polygon into triangles, which the symmetries do not preserve: on the dome rotated
  // by 90 deg the slopes differed by up to 0.19 deg before the far flank.
  const std::vector<CubeSymmetry> group = cubeSymmetries();
  REQUIRE(group.size() == 48);
  std::mt19937 rng(20261225);
  std::uniform_real_distribution<float> mag(0.01f, 1.0f);
  const double dx = 0.05;
  const Vec3 origin(1.25, -3.5, 0.75);
  int checked = 0;
  for (int mask = 1; mask < 255; ++mask) {
    CAPTURE(mask);
    for (int trial = 0; trial < 4; ++trial) {
      std::array<float, 8> v{};
      for (int c = 0; c < 8; ++c) v[size_t(c)] = ((mask >> c) & 1 ? -1.0f : 1.0f) * mag(rng);
      const Vec3 u = (cellSurfacePoint(v, origin, dx) - origin) / dx;  // local coordinates
      // By hand: the mean of the crossings t = va / (va - vb) along each sign-changing edge.
      Vec3 sum = Vec3::Zero();
      int n = 0;
      for (int a = 0; a < 8; ++a) {
        for (int axis = 0; axis < 3; ++axis) {
          if ((a >> axis) & 1) continue;
          const int b = a | (1 << axis);
          if (((mask >> a) & 1) == ((mask >> b) & 1)) continue;
          Vec3 p((a & 1), (a >> 1) & 1, (a >> 2) & 1);
          p[axis] += double(v[size_t(a)]) / (double(v[size_t(a)]) - double(v[size_t(b)]));
          sum += p;
          ++n;
        }
      }
      REQUIRE(n > 0);
      CHECK((u - sum / n).norm() < 1e-12);
      for (const CubeSymmetry& g : group) {
        const Vec3 ug = (cellSurfacePoint(g.applyCorners(v), origin, dx) - origin) / dx;
        CHECK((ug - g.apply(u)).norm() < 1e-12);
        ++checked;
      }
    }
  }
  CHECK(checked == 254 * 4 * 48);
  // No surface: the centre.
  std::array<float, 8> air{};
  air.fill(1.0f);
  CHECK((cellSurfacePoint(air, origin, dx) - (origin + Vec3::Constant(0.5 * dx))).norm() < 1e-15);
}
