// ChunkedMesher: closed crack-free surfaces across chunk seams, area and volume of a sphere,
// normals, exact plane meshes, and incremental updates equal to full rebuilds, bit for bit.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <numbers>
#include <vector>

#include "core/error.h"
#include "levelset/sparse_grid.h"
#include "mesh/chunked_mesher.h"

using namespace terracut;

namespace {

// Write an SDF into every vertex of the grid (set() clamps to [-dx, dx], as in the real grid).
void fill(SparseGrid& g, const std::function<double(const Vec3&)>& sdf) {
  const Vec3i d = g.dims();
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) g.set(i, j, k, float(sdf(g.position(i, j, k))));
}

struct Sphere {
  Vec3 c;
  double r;
  double operator()(const Vec3& p) const { return (p - c).norm() - r; }
};

struct SurfaceCheck {
  int open_or_nonmanifold_edges = 0;  ///< directed edges not matched by exactly one reverse
  double area = 0.0;                  ///< [m^2]
  double volume = 0.0;                ///< enclosed, divergence theorem [m^3]
  size_t vertices = 0;                ///< after welding
  size_t triangles = 0;
};

// Weld vertices by exact (bitwise) position, so that seam vertices, which the chunks compute
// independently, only join when they are bit-identical; then count directed edges.
SurfaceCheck checkSurface(const TriangleMesh& m) {
  std::map<std::array<uint32_t, 3>, uint32_t> ids;
  std::vector<uint32_t> remap(m.positions.size());
  for (size_t v = 0; v < m.positions.size(); ++v) {
    std::array<uint32_t, 3> key;
    std::memcpy(key.data(), m.positions[v].data(), sizeof(key));
    remap[v] = ids.emplace(key, uint32_t(ids.size())).first->second;
  }
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  SurfaceCheck s;
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const uint32_t a = remap[m.indices[3 * t]], b = remap[m.indices[3 * t + 1]], c = remap[m.indices[3 * t + 2]];
    ++directed[{a, b}];
    ++directed[{b, c}];
    ++directed[{c, a}];
    const Vec3 p0 = m.positions[m.indices[3 * t]].cast<double>();
    const Vec3 p1 = m.positions[m.indices[3 * t + 1]].cast<double>();
    const Vec3 p2 = m.positions[m.indices[3 * t + 2]].cast<double>();
    s.area += 0.5 * (p1 - p0).cross(p2 - p0).norm();
    s.volume += p0.dot(p1.cross(p2)) / 6.0;
  }
  for (const auto& [e, count] : directed) {
    const auto rev = directed.find({e.second, e.first});
    if (count != 1 || rev == directed.end() || rev->second != 1) ++s.open_or_nonmanifold_edges;
  }
  s.vertices = ids.size();
  s.triangles = m.triangleCount();
  return s;
}

bool bitEqual(const TriangleMesh& a, const TriangleMesh& b) {
  return a.positions.size() == b.positions.size() && a.normals.size() == b.normals.size() &&
         a.indices == b.indices &&
         std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * sizeof(a.positions[0])) == 0 &&
         std::memcmp(a.normals.data(), b.normals.data(), a.normals.size() * sizeof(a.normals[0])) == 0;
}

// Same chunks, same bytes.
void requireSameChunks(const ChunkedMesher& a, const ChunkedMesher& b) {
  REQUIRE(a.chunks().size() == b.chunks().size());
  auto ib = b.chunks().begin();
  for (const auto& [key, mesh] : a.chunks()) {
    CAPTURE(key.x);
    CAPTURE(key.y);
    CAPTURE(key.z);
    REQUIRE(key == ib->first);
    CHECK(bitEqual(mesh, ib->second));
    ++ib;
  }
  CHECK(a.triangleCount() == b.triangleCount());
}

const Sphere kSphere{Vec3(0.013, -0.021, 0.007), 1.0};

SparseGrid sphereGrid(double dx) {
  SparseGrid g(Vec3::Constant(-1.5), Vec3::Constant(1.5), dx);
  fill(g, kSphere);
  return g;
}

}  // namespace

TEST_CASE("chunked mesher: sphere is closed across seams, with area and volume within 1%") {
  // dx = 0.05 around a 1 m sphere (r / dx = 20): SDF exact, clamped to [-dx, dx] by the grid.
  const SparseGrid g = sphereGrid(0.05);
  const double area = 4.0 * std::numbers::pi, volume = 4.0 / 3.0 * std::numbers::pi;
  for (const int C : {8, 16}) {
    CAPTURE(C);
    ChunkedMesher mesher(C);
    mesher.update(g);
    CHECK(mesher.chunks().size() > 8);  // the surface spans many chunks, hence many seams
    const TriangleMesh m = mesher.merged();
    CHECK(m.triangleCount() == mesher.triangleCount());
    const SurfaceCheck s = checkSurface(m);
    CHECK(s.open_or_nonmanifold_edges == 0);
    // Closed genus-0 surface: V - E + F = 2 with E = 3F / 2.
    CHECK(int64_t(s.vertices) - int64_t(3 * s.triangles / 2) + int64_t(s.triangles) == 2);
    CHECK(std::abs(s.area - area) / area < 0.01);
    CHECK(std::abs(s.volume - volume) / volume < 0.01);
    MESSAGE("C=" << C << " area rel err " << (s.area - area) / area << ", volume rel err "
                 << (s.volume - volume) / volume << ", triangles " << s.triangles);
    // Normals from the SDF gradient: unit length, outwards.
    double worst = 1.0;
    for (size_t v = 0; v < m.positions.size(); ++v) {
      const Vec3 radial = (m.positions[v].cast<double>() - kSphere.c).normalized();
      worst = std::min(worst, radial.dot(m.normals[v].cast<double>()));
      CHECK(m.normals[v].norm() == doctest::Approx(1.0).scale(0).epsilon(1e-6));
    }
    CHECK(worst > 0.9);
    // Vertices lie on the sphere to within the linear-interpolation error (well below dx).
    double max_dev = 0.0;
    for (const auto& p : m.positions) max_dev = std::max(max_dev, std::abs(kSphere(p.cast<double>())));
    CHECK(max_dev < 0.1 * g.dx());
  }
}

TEST_CASE("chunked mesher: chunk size does not change the surface") {
  const SparseGrid g = sphereGrid(0.05);
  ChunkedMesher a(8), b(16);
  a.update(g);
  b.update(g);
  CHECK(a.triangleCount() == b.triangleCount());
  const SurfaceCheck sa = checkSurface(a.merged()), sb = checkSurface(b.merged());
  CHECK(sa.vertices == sb.vertices);
  CHECK(sa.area == doctest::Approx(sb.area).scale(0).epsilon(1e-9));
  CHECK(sa.volume == doctest::Approx(sb.volume).scale(0).epsilon(1e-9));
}

TEST_CASE("chunked mesher: horizontal plane has the exact triangle count, area and normals") {
  // Soil below z = 0.0123 in a 1.2 x 0.9 x 0.6 m box at dx = 0.05: one quad (2 triangles) per
  // column of cells, area = box footprint, normals exactly +z.
  SparseGrid g(Vec3(0, 0, -0.3), Vec3(1.2, 0.9, 0.3), 0.05);
  fill(g, [](const Vec3& p) { return p.z() - 0.0123; });
  ChunkedMesher mesher(8);
  mesher.update(g);
  const int nx = g.dims().x() - 1, ny = g.dims().y() - 1;
  CHECK(mesher.triangleCount() == size_t(2 * nx * ny));
  const TriangleMesh m = mesher.merged();
  const SurfaceCheck s = checkSurface(m);
  CHECK(s.area == doctest::Approx(1.2 * 0.9).scale(0).epsilon(1e-6));
  CHECK(s.vertices == size_t((nx + 1) * (ny + 1)));
  for (const auto& p : m.positions) CHECK(p.z() == doctest::Approx(0.0123).scale(0).epsilon(1e-6));
  for (const auto& n : m.normals) CHECK((n - Eigen::Vector3f(0, 0, 1)).norm() == 0.0f);
  // Counter-clockwise seen from above.
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const Eigen::Vector3f a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]],
                          c = m.positions[m.indices[3 * t + 2]];
    CHECK((b - a).cross(c - a).z() > 0.0f);
  }
}

TEST_CASE("chunked mesher: uniform grids produce nothing without per-cell work") {
  SparseGrid g(Vec3::Zero(), Vec3::Constant(2.0), 0.05);
  for (int bk = 0; bk < g.blockDims().z(); ++bk)
    for (int bj = 0; bj < g.blockDims().y(); ++bj)
      for (int bi = 0; bi < g.blockDims().x(); ++bi)
        g.setBlockUniform(bi, bj, bk, SparseGrid::BlockState::Soil);
  ChunkedMesher mesher(8);
  mesher.update(g);
  CHECK(mesher.triangleCount() == 0);
  CHECK(mesher.lastStats().chunks_rebuilt == mesher.chunkDims().prod());
  CHECK(mesher.lastStats().chunks_uniform == mesher.lastStats().chunks_rebuilt);
  CHECK(mesher.lastStats().cells_visited == 0);
  CHECK(mesher.changedChunks().empty());
  // Half air, half soil: only the chunks straddling the interface do cell work.
  for (int bj = 0; bj < g.blockDims().y(); ++bj)
    for (int bi = 0; bi < g.blockDims().x(); ++bi) g.setBlockUniform(bi, bj, 4, SparseGrid::BlockState::Air);
  mesher.update(g);
  CHECK(mesher.lastStats().chunks_uniform < mesher.lastStats().chunks_rebuilt);
  CHECK(mesher.triangleCount() > 0);
}

TEST_CASE("chunked mesher: incremental update equals a full rebuild, bit for bit") {
  SparseGrid g = sphereGrid(0.05);
  for (const int C : {8, 16}) {
    CAPTURE(C);
    SparseGrid grid = g;
    ChunkedMesher inc(C);
    inc.update(grid);
    // No change: nothing rebuilt, nothing reported.
    inc.update(grid);
    CHECK(inc.lastStats().chunks_rebuilt == 0);
    CHECK(inc.changedChunks().empty());

    // Carve a box through the top of the sphere (z index 50) that spans chunk seams on every
    // axis (vertex indices 32 and 48 are seams for C = 8 and 16): values become
    // max(f, -box) as a tool would leave them.
    const Vec3i lo(24, 26, 42), hi(40, 38, 58);
    const double dx = grid.dx();
    int changed_values = 0;
    for (int k = lo.z(); k <= hi.z(); ++k)
      for (int j = lo.y(); j <= hi.y(); ++j)
        for (int i = lo.x(); i <= hi.x(); ++i) {
          const Vec3 p = grid.position(i, j, k);
          // Box faces between grid planes, so that no value becomes exactly zero.
          const Vec3 off = dx * Vec3(0.31, 0.27, 0.23);
          const Vec3 blo = grid.position(lo.x() + 2, lo.y() + 2, lo.z() + 2) + off;
          const Vec3 bhi = grid.position(hi.x() - 2, hi.y() - 2, hi.z() + 4) + off;
          const Vec3 q = (p - 0.5 * (blo + bhi)).cwiseAbs() - 0.5 * (bhi - blo);
          const double box = q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
          const float old = grid.get(i, j, k);
          const float nv = std::clamp(std::max(old, float(-box)), -float(dx), float(dx));
          if (nv != old) ++changed_values;
          grid.set(i, j, k, nv);
        }
    REQUIRE(changed_values > 100);
    inc.update(grid);
    CHECK(inc.lastStats().chunks_rebuilt > 0);
    CHECK(inc.lastStats().chunks_rebuilt < inc.chunkDims().prod());
    CHECK(!inc.changedChunks().empty());
    CHECK(std::is_sorted(inc.changedChunks().begin(), inc.changedChunks().end()));
    ChunkedMesher full(C);
    full.fullRebuild(grid);
    requireSameChunks(inc, full);
    // Still closed after the cut (the carved pit is a dent in the sphere).
    CHECK(checkSurface(inc.merged()).open_or_nonmanifold_edges == 0);

    // Single-vertex changes at and next to seams (including ones that only reach a chunk
    // through its gradient stencil): still identical to a full rebuild after each update.
    const int seams[] = {C - 1, C, C + 1, 2 * C - 1, 2 * C, 2 * C + 1};
    int step = 0;
    for (const int s : seams) {
      for (int a = 0; a < 3; ++a) {
        // Index s on axis a, the centre line on the next axis, and the first vertex in the
        // surface band along the third.
        Vec3i v(30, 30, 30);
        v[a] = s;
        const int w = (a + 2) % 3;
        for (int t = 0; t < grid.dims()[w]; ++t) {
          v[w] = t;
          if (std::abs(grid.get(v.x(), v.y(), v.z())) < 0.9f * float(dx)) break;
        }
        grid.set(v.x(), v.y(), v.z(), grid.get(v.x(), v.y(), v.z()) * 0.5f + 0.25f * float(dx) * ((step++ & 1) ? 1 : -1));
        inc.update(grid);
        full.fullRebuild(grid);
        requireSameChunks(inc, full);
      }
    }
    CHECK(checkSurface(inc.merged()).open_or_nonmanifold_edges == 0);
  }
}

TEST_CASE("chunked mesher: a chunk that becomes empty is reported and dropped") {
  // A small sphere inside one chunk region, then erased to air.
  SparseGrid g(Vec3::Zero(), Vec3::Constant(1.6), 0.05);
  const Sphere s{Vec3(0.6137, 0.5829, 0.6311), 0.1213};  // no vertex exactly on the surface
  fill(g, s);
  ChunkedMesher mesher(8);
  mesher.update(g);
  const auto before = mesher.chunks();
  REQUIRE(!before.empty());
  CHECK(mesher.changedChunks().size() == before.size());
  CHECK(checkSurface(mesher.merged()).open_or_nonmanifold_edges == 0);
  for (int bk = 0; bk < g.blockDims().z(); ++bk)
    for (int bj = 0; bj < g.blockDims().y(); ++bj)
      for (int bi = 0; bi < g.blockDims().x(); ++bi) g.setBlockUniform(bi, bj, bk, SparseGrid::BlockState::Air);
  mesher.update(g);
  CHECK(mesher.triangleCount() == 0);
  CHECK(mesher.chunks().empty());
  std::vector<ChunkKey> keys;
  for (const auto& [key, m] : before) keys.push_back(key);
  CHECK(mesher.changedChunks() == keys);
  for (const ChunkKey& k : keys) CHECK(mesher.chunkMesh(k) == nullptr);
}

TEST_CASE("chunked mesher: two spheres touching diagonally give closed surfaces (ambiguous faces)") {
  // Centres at (-q, -q, z0) and (q + dx, q + dx, z0) relative to a cell corner: the cell face
  // in the plane z = z0 has soil at two diagonal corners only (checkerboard face), and the
  // neighbouring cells see ambiguous faces too. Both cells sharing each such face must agree.
  const double dx = 0.05, r = 0.3, q = 0.2;
  SparseGrid g(Vec3::Constant(-0.8), Vec3::Constant(0.85), dx);
  const Vec3 corner = g.position(16, 16, 16);
  // Small offsets keep every grid value away from exactly zero (a vertex on a grid corner would
  // be welded with its neighbours by the position-based check).
  const Vec3 eps(0.0013, 0.0007, 0.0011);
  const Sphere a{corner + Vec3(-q, -q, 0.0) + eps, r}, b{corner + Vec3(q + dx, q + dx, 0.0) + eps, r};
  fill(g, [&](const Vec3& p) { return std::min(a(p), b(p)); });
  // The face of cell (16, 16, 16) at z = z0 is a checkerboard: soil at (16,16) and (17,17).
  REQUIRE(g.get(16, 16, 16) < 0.0f);
  REQUIRE(g.get(17, 17, 16) < 0.0f);
  REQUIRE(g.get(17, 16, 16) >= 0.0f);
  REQUIRE(g.get(16, 17, 16) >= 0.0f);
  for (const int C : {8, 16}) {
    CAPTURE(C);
    ChunkedMesher mesher(C);
    mesher.update(g);
    const SurfaceCheck s = checkSurface(mesher.merged());
    CHECK(s.open_or_nonmanifold_edges == 0);
    // Soil is separated across ambiguous faces, so the two spheres stay two genus-0
    // surfaces: Euler characteristic 4.
    CHECK(int64_t(s.vertices) - int64_t(3 * s.triangles / 2) + int64_t(s.triangles) == 4);
    const double v = 2.0 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    CHECK(std::abs(s.volume - v) / v < 0.03);
  }
}

TEST_CASE("chunked mesher: rejects bad chunk sizes") {
  CHECK_THROWS_AS(ChunkedMesher(1), Error);
  CHECK_THROWS_AS(ChunkedMesher(65), Error);
}
