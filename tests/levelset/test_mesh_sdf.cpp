// Triangle-mesh signed distance (src/levelset/mesh_sdf.*, Baerentzen & Aanaes 2002) and the
// OBJ reader (src/levelset/obj_loader.*).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <sstream>

#include "core/error.h"
#include "levelset/mesh_sdf.h"
#include "levelset/obj_loader.h"

using namespace terracut;
using Tri = Eigen::Vector3i;

namespace {

// Deterministic, library-independent random numbers (xorshift64*).
struct Rng {
  uint64_t s;
  double uniform(double a, double b) {
    s ^= s >> 12; s ^= s << 25; s ^= s >> 27;
    return a + (b - a) * double((s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
  }
};

// Axis-aligned box as 12 outward-oriented triangles.
void boxMesh(const Vec3& lo, const Vec3& hi, std::vector<Vec3>& v, std::vector<Tri>& t) {
  v.clear();
  t.clear();
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    t.emplace_back(f[0], f[1], f[2]);
    t.emplace_back(f[0], f[2], f[3]);
  }
}

double boxSdf(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  const Vec3 c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const Vec3 q = (p - c).cwiseAbs() - h;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// Icosahedron subdivided `levels` times, vertices projected on the unit sphere.
void icosphere(int levels, std::vector<Vec3>& v, std::vector<Tri>& t) {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  v = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
       {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  for (auto& p : v) p.normalize();
  t = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
       {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
       {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = int(v.size()) - 1;
    };
    std::vector<Tri> next;
    for (const Tri& f : t) {
      const int a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      next.emplace_back(f[0], a, c);
      next.emplace_back(f[1], b, a);
      next.emplace_back(f[2], c, b);
      next.emplace_back(a, b, c);
    }
    t = std::move(next);
  }
}

// Brute-force unsigned distance to the triangles (closest point by dense barycentric
// projection is overkill: reuse the signed query on one-triangle meshes).
double bruteDistance(const std::vector<Vec3>& v, const std::vector<Tri>& t, const Vec3& p) {
  double best = 1e300;
  for (const Tri& f : t) {
    const MeshSdf one({v[f[0]], v[f[1]], v[f[2]]}, {Tri(0, 1, 2)});
    best = std::min(best, one.distance(p));
  }
  return best;
}

}  // namespace

TEST_CASE("mesh sdf: box of 12 triangles is exact, sign right near edges and corners") {
  const Vec3 lo(-0.3, -0.2, -0.1), hi(0.4, 0.25, 0.3);
  std::vector<Vec3> v;
  std::vector<Tri> t;
  boxMesh(lo, hi, v, t);
  const MeshSdf sdf(v, t);
  CHECK(sdf.triangles().size() == 12);
  CHECK(sdf.isClosed());
  CHECK(sdf.bounds().lo.isApprox(lo));
  CHECK(sdf.bounds().hi.isApprox(hi));
  const double dx = 0.05;
  double max_err = 0.0;
  int sign_errors = 0, n = 0;
  for (int k = -12; k <= 12; ++k)
    for (int j = -12; j <= 12; ++j)
      for (int i = -12; i <= 12; ++i) {
        const Vec3 p = Vec3(0.05, 0.025, 0.1) + dx * Vec3(i, j, k) + Vec3(1e-3, 2e-3, 3e-3);
        Vec3 c;
        const double d = sdf.signedDistance(p, &c);
        const double e = boxSdf(p, lo, hi);
        max_err = std::max(max_err, std::abs(d - e));
        sign_errors += (d < 0) != (e < 0);
        CHECK(std::abs((p - c).norm() - std::abs(d)) < 1e-12);
        ++n;
      }
  // Points just off every edge and corner, inside and outside, on the diagonal bisectors
  // where a face normal alone gives the wrong sign for half of them.
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 cpt = v[corner];
    const Vec3 out = (cpt - 0.5 * (lo + hi)).cwiseSign();
    for (double s : {1e-4, -1e-4, 1e-2, -1e-2}) {
      for (int mask = 1; mask < 8; ++mask) {  // corner (mask 7) and edges/faces towards it
        // Mostly along the masked axes, a little along the others: strictly inside for
        // s < 0, outside (in the corner, edge or face region) for s > 0.
        Vec3 dir;
        for (int a = 0; a < 3; ++a) dir[a] = out[a] * ((mask & (1 << a)) ? 1.0 : 0.3);
        const Vec3 p = cpt + s * dir.normalized();
        const double d = sdf.signedDistance(p);
        const double e = boxSdf(p, lo, hi);
        max_err = std::max(max_err, std::abs(d - e));
        sign_errors += (d < 0) != (e < 0);
        ++n;
      }
    }
  }
  // Near the middle of every edge (its Voronoi region outside, the bisector inside).
  for (int axis = 0; axis < 3; ++axis)
    for (int sa = 0; sa < 2; ++sa)
      for (int sb = 0; sb < 2; ++sb) {
        const int a = (axis + 1) % 3, b = (axis + 2) % 3;
        Vec3 m = 0.5 * (lo + hi), dir = Vec3::Zero();
        m[a] = sa ? hi[a] : lo[a];
        m[b] = sb ? hi[b] : lo[b];
        dir[a] = sa ? 1.0 : -1.0;
        dir[b] = sb ? 1.0 : -1.0;
        dir[axis] = 0.01;
        for (double s : {1e-5, -1e-5, 3e-3, -3e-3}) {
          const Vec3 p = m + s * dir.normalized();
          const double d = sdf.signedDistance(p);
          const double e = boxSdf(p, lo, hi);
          max_err = std::max(max_err, std::abs(d - e));
          sign_errors += (d < 0) != (e < 0);
          ++n;
        }
      }
  MESSAGE("box: " << n << " points, max |error| = " << max_err << " m = " << max_err / dx << " dx");
  CHECK(sign_errors == 0);
  CHECK(max_err < 1e-12);
}

TEST_CASE("mesh sdf: icosphere against the analytic sphere") {
  std::vector<Vec3> v;
  std::vector<Tri> t;
  icosphere(4, v, t);
  REQUIRE(t.size() == 20 * 256);
  const MeshSdf sdf(v, t);
  CHECK(sdf.isClosed());
  // Hausdorff gap between the unit sphere and its inscribed mesh: the largest sag,
  // 1 - (distance from the centre to the nearest face plane).
  double sag = 0.0;
  for (const Tri& f : t) {
    const Vec3 n = (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]).normalized();
    sag = std::max(sag, 1.0 - std::abs(n.dot(v[f[0]])));
  }
  const double dx = 0.05;
  double max_err = 0.0;
  int sign_errors = 0, n = 0, near = 0;
  for (int k = -30; k <= 30; ++k)
    for (int j = -30; j <= 30; ++j)
      for (int i = -30; i <= 30; ++i) {
        const Vec3 p = dx * Vec3(i + 0.123, j + 0.271, k + 0.337);
        const double d = sdf.signedDistance(p);
        const double e = p.norm() - 1.0;
        max_err = std::max(max_err, std::abs(d - e));
        // The sign must match wherever the surfaces do not straddle the point.
        if (std::abs(e) > sag) sign_errors += (d < 0) != (e < 0);
        else ++near;
        ++n;
      }
  MESSAGE("icosphere (5120 triangles): " << n << " points, max |error| = " << max_err / dx
                                         << " dx, sag = " << sag / dx << " dx, " << near << " points within the sag");
  CHECK(sign_errors == 0);
  CHECK(max_err <= sag + 1e-12);
  CHECK(max_err > 0.5 * sag);  // the comparison is not vacuous
}

TEST_CASE("mesh sdf: the BVH finds the same distance as brute force") {
  std::vector<Vec3> v;
  std::vector<Tri> t;
  icosphere(2, v, t);
  for (auto& p : v) p = p.cwiseProduct(Vec3(1.0, 0.6, 0.3));  // an ellipsoid: unequal faces
  const MeshSdf sdf(v, t);
  Rng rng{12345};
  for (int s = 0; s < 300; ++s) {
    const Vec3 p(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    CAPTURE(p.transpose());
    CHECK(sdf.distance(p) == doctest::Approx(bruteDistance(v, t, p)).scale(0).epsilon(1e-14));
  }
}

// First hit of the ray o + t d, t in (t_min, t_max], by brute force: each triangle's plane,
// then the hit point inside the triangle by the signs of three edge cross products (not the
// barycentric solve of MeshSdf::rayHit).
double bruteRay(const std::vector<Vec3>& v, const std::vector<Tri>& t, const Vec3& o, const Vec3& d,
                double t_min, double t_max) {
  double best = std::numeric_limits<double>::infinity();
  for (const Tri& f : t) {
    const Vec3 &a = v[f[0]], &b = v[f[1]], &c = v[f[2]];
    const Vec3 n = (b - a).cross(c - a);
    const double den = n.dot(d);
    if (den == 0.0) continue;
    const double s = n.dot(a - o) / den;
    if (!(s > t_min && s <= t_max)) continue;
    const Vec3 q = o + s * d;
    const double e0 = (b - a).cross(q - a).dot(n), e1 = (c - b).cross(q - b).dot(n), e2 = (a - c).cross(q - c).dot(n);
    if (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) best = std::min(best, s);
  }
  return best;
}

TEST_CASE("mesh sdf: ray hits on a box, through a shared edge, and against brute force on an ellipsoid") {
  std::vector<Vec3> v;
  std::vector<Tri> t;
  boxMesh(Vec3::Zero(), Vec3::Ones(), v, t);
  const MeshSdf box(v, t);
  const double inf = std::numeric_limits<double>::infinity();
  CHECK(box.rayHit(Vec3::Constant(0.5), Vec3::UnitX(), 1e-9, 10.0) == doctest::Approx(0.5).scale(0).epsilon(1e-15));
  CHECK(box.rayHit(Vec3(0.2, 0.3, 0.5), Vec3(1, 1, 0).normalized(), 1e-9, 10.0) ==
        doctest::Approx(0.7 * std::sqrt(2.0)).scale(0).epsilon(1e-14));
  // (0.3, 0.3) lies on the diagonal that the two triangles of the face z = 0 share.
  CHECK(box.rayHit(Vec3(0.3, 0.3, -1.0), Vec3::UnitZ(), 1e-9, 10.0) == doctest::Approx(1.0).scale(0).epsilon(1e-15));
  CHECK(box.rayHit(Vec3(0.3, 0.3, -1.0), Vec3::UnitZ(), 1e-9, 0.9) == inf);  // beyond t_max
  CHECK(box.rayHit(Vec3(2.0, 2.0, 2.0), Vec3::UnitX(), 1e-9, 10.0) == inf);  // misses
  CHECK(box.rayHit(Vec3(0.5, 0.5, 0.0), -Vec3::UnitZ(), 1e-9, 10.0) == inf);  // leaves the face it starts on
  CHECK(box.rayHit(Vec3(0.5, 0.5, 0.0), Vec3::UnitZ(), 1e-9, 10.0) == doctest::Approx(1.0).scale(0).epsilon(1e-15));
  icosphere(3, v, t);
  for (auto& p : v) p = p.cwiseProduct(Vec3(1.0, 0.6, 0.3));
  const MeshSdf ellipsoid(v, t);
  Rng rng{777};
  int hits = 0;
  for (int s = 0; s < 300; ++s) {
    const Vec3 o(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5));
    // Aimed at a point of the ellipsoid's box: most rays hit, some pass its rim.
    const Vec3 aim(rng.uniform(-1, 1), rng.uniform(-0.6, 0.6), rng.uniform(-0.3, 0.3));
    const Vec3 d = (aim - o).normalized();
    CAPTURE(o.transpose());
    CAPTURE(d.transpose());
    const double want = bruteRay(v, t, o, d, 1e-9, 5.0);
    const double got = ellipsoid.rayHit(o, d, 1e-9, 5.0);
    if (std::isfinite(want)) {
      ++hits;
      CHECK(got == doctest::Approx(want).scale(0).epsilon(1e-12));
    } else {
      CHECK(got == inf);
    }
  }
  CHECK(hits > 150);
  CHECK(hits < 300);
}

TEST_CASE("mesh sdf: concave edges of an L-shaped prism") {
  // L = [0,2]x[0,1] U [0,1]x[0,2] in xy, extruded over z in [0, 1]. Vertex 5 = (1,1) is the
  // reflex corner; fans from it triangulate the caps.
  const std::vector<Vec2> poly = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  std::vector<Vec3> v;
  for (const auto& q : poly) v.emplace_back(q.x(), q.y(), 0.0);
  for (const auto& q : poly) v.emplace_back(q.x(), q.y(), 1.0);
  std::vector<Tri> t;
  const int r = 3;  // reflex vertex
  for (int i = 0; i < 6; ++i) {
    const int a = (r + 1 + i) % 6, b = (r + 2 + i) % 6;
    if (a == r || b == r) continue;
    t.emplace_back(r + 6, a + 6, b + 6);  // top, counter-clockwise seen from +z
    t.emplace_back(r, b, a);              // bottom
  }
  for (int i = 0; i < 6; ++i) {
    const int j = (i + 1) % 6;
    t.emplace_back(i, j, j + 6);
    t.emplace_back(i, j + 6, i + 6);
  }
  const MeshSdf sdf(v, t);
  REQUIRE(sdf.isClosed());
  CHECK(sdf.triangles().size() == 20);
  auto boxA = [](const Vec3& p) { return boxSdf(p, Vec3(0, 0, 0), Vec3(2, 1, 1)); };
  auto boxB = [](const Vec3& p) { return boxSdf(p, Vec3(0, 0, 0), Vec3(1, 2, 1)); };
  int sign_errors = 0, n = 0;
  double max_err_out = 0.0;
  for (int k = -3; k <= 23; ++k)
    for (int j = -3; j <= 43; ++j)
      for (int i = -3; i <= 43; ++i) {
        const Vec3 p = 0.05 * Vec3(i + 0.31, j + 0.17, k + 0.41);
        const double e = std::min(boxA(p), boxB(p));  // exact outside the union
        const double d = sdf.signedDistance(p);
        sign_errors += (d < 0) != (e < 0);
        if (e > 0) max_err_out = std::max(max_err_out, std::abs(d - e));
        ++n;
      }
  // Just outside the concave edge (1,1,z), along the bisector: air.
  for (double s : {1e-6, 1e-3, 0.1}) {
    const Vec3 p = Vec3(1, 1, 0.5) + s * Vec3(1, 1, 0).normalized();
    CHECK(sdf.signedDistance(p) > 0.0);
    const Vec3 q = Vec3(1, 1, 0.5) - s * Vec3(1, 1, 0).normalized();
    CHECK(sdf.signedDistance(q) < 0.0);
  }
  MESSAGE("L prism: " << n << " points, max |error| outside = " << max_err_out);
  CHECK(sign_errors == 0);
  CHECK(max_err_out < 1e-12);
}

TEST_CASE("mesh sdf: open sheet signs by side, degenerate and bad input") {
  // Flat sheet z = 0 over [0, 2]^2, 2x2 quads, normals up.
  std::vector<Vec3> v;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) v.emplace_back(i, j, 0.0);
  std::vector<Tri> t;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const int a = j * 3 + i;
      t.emplace_back(a, a + 1, a + 4);
      t.emplace_back(a, a + 4, a + 3);
    }
  t.emplace_back(0, 1, 2);  // collinear: zero area, dropped
  const MeshSdf sdf(v, t);
  CHECK(sdf.droppedDegenerate() == 1);
  CHECK(!sdf.isClosed());
  CHECK(sdf.signedDistance(Vec3(0.3, 1.7, 0.25)) == doctest::Approx(0.25).scale(0));
  CHECK(sdf.signedDistance(Vec3(1.0, 1.0, -3.0)) == doctest::Approx(-3.0).scale(0));
  CHECK(sdf.signedDistance(Vec3(1.0, 1.0, 1e-9)) > 0.0);  // on an interior vertex
  CHECK(sdf.signedDistance(Vec3(1.0, 0.5, -1e-9)) < 0.0);  // on an interior edge
  // Beyond the boundary edge the sheet acts as extended by its boundary face's plane.
  CHECK(sdf.signedDistance(Vec3(2.5, 1.0, 0.1)) > 0.0);
  CHECK(sdf.signedDistance(Vec3(2.5, 1.0, -0.1)) < 0.0);
  CHECK_THROWS_AS(MeshSdf(v, {Tri(0, 1, 9)}), Error);
  CHECK_THROWS_AS(MeshSdf(v, {Tri(0, 1, 2)}), Error);  // nothing left
}

TEST_CASE("obj: v/f records, polygons, negative indices, slash forms") {
  std::istringstream in(
      "# a unit square and a triangle\n"
      "mtllib x.mtl\no square\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\n"
      "vt 0 0\nvn 0 0 1\n"
      "f 1/1/1 2/1/1 3//1 4\n"
      "v 0 0 1\n"
      "f -5 -4 \\\n -1\n"
      "s off\nusemtl rock\n");
  const ObjMesh m = parseObj(in, "inline.obj");
  REQUIRE(m.vertices.size() == 5);
  REQUIRE(m.triangles.size() == 3);
  CHECK(m.triangles[0] == Tri(0, 1, 2));
  CHECK(m.triangles[1] == Tri(0, 2, 3));
  CHECK(m.triangles[2] == Tri(0, 1, 4));
  CHECK(m.vertices[4] == Vec3(0, 0, 1));
}

TEST_CASE("obj: errors name the file and the line") {
  auto message = [](const std::string& text) -> std::string {
    std::istringstream in(text);
    try {
      parseObj(in, "bad.obj");
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  CHECK(message("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n").find("bad.obj:4:") == 0);
  CHECK(message("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").find("bad.obj:4: face index 0") == 0);
  CHECK(message("v 0 0 0\nv 1 x 0\n").find("bad.obj:2: bad number") == 0);
  // Beyond the scene's bound on every number: a vertex at 1e15 m was read (a plate carved
  // 1.9x its volume), one at 1e160 m gave a NaN motion in the carve.
  CHECK(message("v 0 0 0\nv 1 1e15 0\n").find("bad.obj:2: coordinate '1e15' is beyond +-1e12 m") == 0);
  CHECK(message("v 0 0 -1e160\n").find("bad.obj:1: coordinate '-1e160'") == 0);
  CHECK(message("v 0 0 1e12\nv 1 0 0\nv 0 1 0\nf 1 2 3\n") == "");  // at the bound: read
  CHECK(message("v 0 0 0\nv 1 0 0\n\nf 1 2\n").find("bad.obj:4: face needs") == 0);
  CHECK(message("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 -4 2\n").find("bad.obj:4:") == 0);
  CHECK(message("v 0 0 0\n").find("no faces") != std::string::npos);
  CHECK_THROWS_AS(loadObj("/nonexistent/terrain.obj"), Error);
}
