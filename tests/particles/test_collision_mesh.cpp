// simplifyPlanarChunk (src/particles/collision_mesh.h): planar chunks become a fan with the
// same area and plane; anything else is left alone.
#include <doctest/doctest.h>

#include <cmath>

#include "levelset/sparse_grid.h"
#include "mesh/chunked_mesher.h"
#include "particles/collision_mesh.h"

using namespace terracut;

namespace {

double area(const TriangleMesh& m) {
  double a = 0.0;
  for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const Eigen::Vector3d p0 = m.positions[m.indices[t]].cast<double>();
    const Eigen::Vector3d p1 = m.positions[m.indices[t + 1]].cast<double>();
    const Eigen::Vector3d p2 = m.positions[m.indices[t + 2]].cast<double>();
    a += 0.5 * (p1 - p0).cross(p2 - p0).norm();
  }
  return a;
}

/// Grid with soil below z = h(x, y) (clamped vertical distance), meshed in chunks of 8 cells.
template <class H>
ChunkedMesher meshHeight(SparseGrid& g, H h) {
  const Vec3i d = g.dims();
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) {
        const Vec3 p = g.position(i, j, k);
        g.set(i, j, k, float(p.z() - h(p.x(), p.y())));
      }
  ChunkedMesher m(8);
  m.update(g);
  return m;
}

}  // namespace

TEST_CASE("a flat chunk becomes two triangles with the same area and height") {
  SparseGrid g(Vec3(0, 0, -0.4), Vec3(0.8, 0.8, 0.4), 0.05);
  const ChunkedMesher m = meshHeight(g, [](double, double) { return 0.0123; });
  int simplified = 0;
  for (const auto& [key, mesh] : m.chunks()) {
    TriangleMesh out;
    if (!simplifyPlanarChunk(mesh, out)) continue;
    ++simplified;
    CHECK(out.indices.size() == 6);
    CHECK(area(out) == doctest::Approx(area(mesh)).scale(0).epsilon(1e-6));
    for (const auto& p : out.positions) CHECK(p.z() == doctest::Approx(0.0123).scale(0).epsilon(1e-6));
  }
  CHECK(simplified == int(m.chunks().size()));
  CHECK(simplified > 0);
}

TEST_CASE("a curved chunk is left unchanged") {
  SparseGrid g(Vec3(0, 0, -0.4), Vec3(0.8, 0.8, 0.4), 0.05);
  const ChunkedMesher m = meshHeight(g, [](double x, double y) { return 0.1 * std::sin(6 * x) * std::cos(5 * y); });
  REQUIRE(!m.chunks().empty());
  for (const auto& [key, mesh] : m.chunks()) {
    TriangleMesh out;
    out.indices = {7, 7, 7};
    CHECK_FALSE(simplifyPlanarChunk(mesh, out));
    CHECK(out.indices.size() == 3);  // untouched
  }
}
