// Initial soil surface f_{s,0} (src/levelset/terrain.*): analytic terrains, heightmaps and
// OBJ sheets, and the block-classifying grid fill against a dense brute-force fill.
#include <doctest/doctest.h>

#include <stb_image_write.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "core/error.h"
#include "levelset/obj_loader.h"
#include "levelset/terrain.h"

using namespace terracut;
namespace fs = std::filesystem;

namespace {

struct Rng {  // xorshift64*: deterministic on every platform
  uint64_t s;
  double uniform(double a, double b) {
    s ^= s >> 12; s ^= s << 25; s ^= s >> 27;
    return a + (b - a) * double((s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
  }
};

class TiltedPlane final : public Terrain {
 public:
  TiltedPlane(double h0, double theta) : h0_(h0), n_(-std::sin(theta), 0.0, std::cos(theta)) {}
  double sdf(const Vec3& p) const override { return n_.dot(p - Vec3(0, 0, h0_)); }

 private:
  double h0_;
  Vec3 n_;
};

struct FillCheck {
  long mismatches = 0;       ///< vertices whose grid value differs from the brute-force fill
  long uniform_in_band = 0;  ///< vertices with |f| < dx inside blocks stored as uniform
  long vertices = 0;
};

// Dense brute force: every in-grid vertex evaluated (in the band) and clamped like SparseGrid::set.
FillCheck bruteCompare(const SparseGrid& g, const Terrain& t) {
  FillCheck r;
  const float fdx = float(g.dx());
  constexpr int B = SparseGrid::kBlock;
  for (int k = 0; k < g.dims().z(); ++k)
    for (int j = 0; j < g.dims().y(); ++j)
      for (int i = 0; i < g.dims().x(); ++i) {
        // The grid's value: the terrain's distance clamped to the band (Terrain::sdfColumnBand,
        // sdf() and a clamp for all but the heightmap).
        const Vec3 p = g.position(i, j, k);
        double f;
        t.sdfColumnBand(p.x(), p.y(), &p.z(), 1, g.dx(), &f);
        const float want = std::clamp(float(f), -fdx, fdx);
        r.mismatches += g.get(i, j, k) != want;
        // A vertex strictly inside the band must live in a dense block.
        if (std::abs(want) < fdx && g.blockState(i / B, j / B, k / B) != SparseGrid::BlockState::Dense)
          ++r.uniform_in_band;
        ++r.vertices;
      }
  return r;
}

fs::path tempDir() { return fs::temp_directory_path() / ("terracut_test_terrain_" + std::to_string(getpid())); }

// Removes this process's scratch files when the test executable exits.
struct TempDirCleanup {
  ~TempDirCleanup() {
    std::error_code ec;
    fs::remove_all(tempDir(), ec);
  }
} temp_dir_cleanup;

std::string tempPath(const std::string& name) {
  const fs::path dir = tempDir();
  fs::create_directories(dir);
  return (dir / name).string();
}

void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f << bytes;
}

}  // namespace

TEST_CASE("terrain: plane fill equals the dense brute force, dense blocks follow the surface") {
  for (double h : {0.0, 0.0123, 0.2, -0.1749}) {
    CAPTURE(h);
    SparseGrid g(Vec3(-1, -0.5, -0.6), Vec3(1.3, 0.9, 0.5), 0.05);
    auto t = makePlaneTerrain(h);
    fillGrid(g, *t);
    const FillCheck c = bruteCompare(g, *t);
    CHECK(c.mismatches == 0);
    CHECK(c.uniform_in_band == 0);
    // One or two blocks per block column carry the band; nothing else is stored.
    const long columns = long(g.blockDims().x()) * g.blockDims().y();
    CHECK(long(g.denseBlockCount()) >= columns);
    CHECK(long(g.denseBlockCount()) <= 2 * columns);
    // Exact values: z - h, clamped.
    CHECK(g.get(3, 4, 12) == std::clamp(float(g.position(3, 4, 12).z() - h), -0.05f, 0.05f));
  }
}

TEST_CASE("terrain: dome fill against the analytic SDF and the brute force") {
  const double h = 0.05, r = 0.8, H = 0.3, dx = 0.05;
  const Vec2 c(0.4, -0.2);
  auto t = makeDomeTerrain(h, c, r, H);
  SparseGrid g(Vec3(-1, -1.5, -0.5), Vec3(1.8, 1.2, 0.7), dx);
  fillGrid(g, *t);
  const FillCheck fc = bruteCompare(g, *t);
  CHECK(fc.mismatches == 0);
  CHECK(fc.uniform_in_band == 0);
  // Analytic: sphere radius R = (r^2 + H^2) / 2H, centre height h + H - R.
  const double R = (r * r + H * H) / (2 * H);
  const Vec3 centre(c.x(), c.y(), h + H - R);
  double max_err = 0.0;
  for (int k = 0; k < g.dims().z(); ++k)
    for (int j = 0; j < g.dims().y(); ++j)
      for (int i = 0; i < g.dims().x(); ++i) {
        const Vec3 p = g.position(i, j, k);
        const double radial = (p.head<2>() - c).norm();
        double exact;
        if (radial > r + 2 * dx || p.z() < h - 2 * dx) continue;  // judged below / by brute force
        // Points above the plane over the cap: the exact distance is the sphere's, when the
        // closest sphere point is on the cap (its ray from the centre exits above the plane).
        const Vec3 q = centre + R * (p - centre).normalized();
        if (q.z() < h + 1e-9) continue;
        exact = (p - centre).norm() - R;
        if (p.z() > h) exact = std::min(exact, p.z() - h);
        const float want = std::clamp(float(exact), -float(dx), float(dx));
        max_err = std::max(max_err, double(std::abs(g.get(i, j, k) - want)));
      }
  MESSAGE("dome: max |grid - analytic| over the cap = " << max_err / dx << " dx");
  CHECK(max_err < 1e-6 * dx);
  // The apex: along the centre column the zero crossing sits at h + H.
  const int ic = int(std::lround((c.x() - g.origin().x()) / dx));
  const int jc = int(std::lround((c.y() - g.origin().y()) / dx));
  REQUIRE(g.position(ic, jc, 0).head<2>().isApprox(c, 1e-9));
  double zero = NAN;
  for (int k = 0; k + 1 < g.dims().z(); ++k) {
    const double a = g.get(ic, jc, k), b = g.get(ic, jc, k + 1);
    if (a < 0 && b >= 0) zero = g.position(ic, jc, k).z() + dx * a / (a - b);
  }
  CHECK(zero == doctest::Approx(h + H).scale(0).epsilon(1e-6));
  // Far from the dome it is the plane.
  CHECK(t->sdf(Vec3(-0.9, 1.1, 0.3)) == doctest::Approx(0.3 - h).scale(0));
  CHECK_THROWS_AS(makeDomeTerrain(0, c, 0.0, 1.0), Error);
  CHECK_THROWS_AS(makeDomeTerrain(0, c, 1.0, -1.0), Error);
}

TEST_CASE("terrain: fill is independent of the thread count, tilted planes match brute force") {
  for (double deg : {0.0, 10.0, 20.0, 30.0, 63.0}) {
    CAPTURE(deg);
    TiltedPlane t(0.07, deg * M_PI / 180.0);
    SparseGrid a(Vec3(-1, -0.7, -1.1), Vec3(1.2, 0.75, 1.05), 0.05);
    SparseGrid b(Vec3(-1, -0.7, -1.1), Vec3(1.2, 0.75, 1.05), 0.05);
    fillGrid(a, t, 1);
    fillGrid(b, t, 2);
    const FillCheck c = bruteCompare(b, t);
    CHECK(c.mismatches == 0);
    CHECK(c.uniform_in_band == 0);
    long diff = 0;
    for (int k = 0; k < a.dims().z(); ++k)
      for (int j = 0; j < a.dims().y(); ++j)
        for (int i = 0; i < a.dims().x(); ++i) diff += a.get(i, j, k) != b.get(i, j, k);
    CHECK(diff == 0);
    CHECK(a.denseBlockCount() == b.denseBlockCount());
    // Refilling a used grid overwrites everything.
    fillGrid(a, *makePlaneTerrain(0.3));
    CHECK(bruteCompare(a, *makePlaneTerrain(0.3)).mismatches == 0);
  }
}

TEST_CASE("terrain: sine relief SDF is a lower bound with the exact sign, first-order accurate") {
  std::vector<SineWave> waves = {{0.2, Vec2(2.0, 0.5), 0.3}, {0.05, Vec2(-1.0, 6.0), 1.1}};
  auto t = makeSineTerrain(0.1, waves);
  auto height = [&](double x, double y) {
    double z = 0.1;
    for (const auto& w : waves) z += w.amplitude * std::cos(w.wavevector.dot(Vec2(x, y)) + w.phase);
    return z;
  };
  SparseGrid g(Vec3(-1, -1, -0.6), Vec3(1, 1, 0.6), 0.05);
  fillGrid(g, *t);
  const FillCheck fc = bruteCompare(g, *t);
  CHECK(fc.mismatches == 0);
  CHECK(fc.uniform_in_band == 0);
  // True distance by brute force over a fine lattice of surface points around p.
  Rng rng{777};
  double worst_band = 0.0;
  int violations = 0;
  for (int s = 0; s < 40; ++s) {
    const Vec3 p(rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8), 0.0);
    const Vec3 q(p.x(), p.y(), height(p.x(), p.y()) + rng.uniform(-0.06, 0.06));
    double d = 1e300;
    const int n = 200;
    for (int jj = -n; jj <= n; ++jj)
      for (int ii = -n; ii <= n; ++ii) {
        const double x = q.x() + 0.12 * ii / n, y = q.y() + 0.12 * jj / n;
        d = std::min(d, (Vec3(x, y, height(x, y)) - q).norm());
      }
    const double f = t->sdf(q);
    const double sign = q.z() > height(q.x(), q.y()) ? 1.0 : -1.0;
    CHECK(f * sign >= 0.0);
    // Lattice spacing 0.6 mm overestimates d by at most (spacing^2 / 8) / d-ish: allow 1e-5.
    violations += std::abs(f) > d + 1e-5;
    worst_band = std::max(worst_band, (d - std::abs(f)) / 0.05);
  }
  MESSAGE("sine relief: |f| below the true distance by at most " << worst_band << " dx (|e| < 1.2 dx)");
  CHECK(violations == 0);
  CHECK(worst_band < 0.1);
}

TEST_CASE("terrain: heightmaps (PGM P5 16-bit, P2, PNG) map grey to [z0, z1], rows north up") {
  // 16 x 9 pixels, grey rising along x (c * 65535 / 15 is an integer: an exact ramp).
  const int W = 16, Hh = 9;
  std::string p5 = "P5\n# ramp\n16 9\n65535\n";
  for (int r = 0; r < Hh; ++r)
    for (int c = 0; c < W; ++c) {
      const int v = c * 65535 / (W - 1);
      p5 += char(v >> 8);
      p5 += char(v & 255);
    }
  const std::string path5 = tempPath("ramp16.pgm");
  writeFile(path5, p5);
  const double z0 = -0.2, z1 = 0.4, sx = 3.0, sy = 2.0;
  auto t = makeHeightmapTerrain(path5, Vec2(sx, sy), z0, z1);
  const double theta = std::atan((z1 - z0) / sx);
  TiltedPlane plane(z0, theta);
  Rng rng{99};
  double max_err = 0.0;
  for (int s = 0; s < 500; ++s) {
    const Vec3 p(rng.uniform(0.0, sx), rng.uniform(0.0, sy), rng.uniform(-0.5, 0.7));
    max_err = std::max(max_err, std::abs(t->sdf(p) - plane.sdf(p)));
  }
  CHECK(max_err < 1e-12);  // a planar heightmap gives the exact plane distance
  // Clamped to the edge outside the image.
  CHECK(t->sdf(Vec3(-5.0, 1.0, 0.0)) == doctest::Approx(0.0 - z0).scale(0));
  CHECK(t->sdf(Vec3(9.0, 7.0, 1.0)) == doctest::Approx(1.0 - z1).scale(0));

  // ASCII P2 with a ramp along image rows: row 0 (top) is y = sy.
  std::string p2 = "P2\n3 4\n# comment\n3\n";
  for (int r = 0; r < 4; ++r) p2 += std::to_string(3 - r) + " " + std::to_string(3 - r) + " " + std::to_string(3 - r) + "\n";
  const std::string path2 = tempPath("rows.pgm");
  writeFile(path2, p2);
  auto t2 = makeHeightmapTerrain(path2, Vec2(1.0, 3.0), 0.0, 3.0);
  // Slope 1 (h = y): the SDF is (z - y) / sqrt(2).
  CHECK(t2->sdf(Vec3(0.5, 3.0, 5.0)) == doctest::Approx(2.0 / std::sqrt(2.0)).scale(0));
  CHECK(t2->sdf(Vec3(0.5, 0.0, 5.0)) == doctest::Approx(5.0 / std::sqrt(2.0)).scale(0));
  CHECK(t2->sdf(Vec3(0.5, 1.25, 2.25)) == doctest::Approx(1.0 / std::sqrt(2.0)).scale(0));

  // 8-bit PNG through stb_image, same ramp as the P5 image.
  std::vector<unsigned char> px(W * Hh);
  for (int r = 0; r < Hh; ++r)
    for (int c = 0; c < W; ++c) px[r * W + c] = (unsigned char)(c * 17);
  const std::string pathp = tempPath("ramp8.png");
  REQUIRE(stbi_write_png(pathp.c_str(), W, Hh, 1, px.data(), W) != 0);
  auto tp = makeHeightmapTerrain(pathp, Vec2(sx, sy), z0, z1);
  for (int s = 0; s < 100; ++s) {
    const Vec3 p(rng.uniform(0.0, sx), rng.uniform(0.0, sy), rng.uniform(-0.5, 0.7));
    CHECK(tp->sdf(p) == doctest::Approx(plane.sdf(p)).scale(0).epsilon(1e-12));
  }

  // Bad input.
  writeFile(tempPath("tiny.pgm"), "P2 1 1 255 7\n");
  CHECK_THROWS_AS(makeHeightmapTerrain(tempPath("tiny.pgm"), Vec2(1, 1), 0, 1), Error);
  writeFile(tempPath("short.pgm"), "P5 4 4 255\n abc");
  CHECK_THROWS_AS(makeHeightmapTerrain(tempPath("short.pgm"), Vec2(1, 1), 0, 1), Error);
  writeFile(tempPath("junk.png"), "not an image");
  CHECK_THROWS_AS(makeHeightmapTerrain(tempPath("junk.png"), Vec2(1, 1), 0, 1), Error);
  CHECK_THROWS_AS(makeHeightmapTerrain("/nonexistent/h.png", Vec2(1, 1), 0, 1), Error);
  CHECK_THROWS_AS(makeHeightmapTerrain(path5, Vec2(0, 1), 0, 1), Error);
}

TEST_CASE("terrain: bumpy heightmap SDF never exceeds the true distance") {
  // Random 12 x 10 grey levels: the bilinear surface has kinks and saddles.
  Rng rng{4242};
  std::string p5 = "P5 12 10 255\n";
  for (int i = 0; i < 120; ++i) p5 += char(int(rng.uniform(0, 255.999)));
  const std::string path = tempPath("bumpy.pgm");
  writeFile(path, p5);
  const double sx = 1.1, sy = 0.9, z0 = 0.0, z1 = 0.15;
  auto t = makeHeightmapTerrain(path, Vec2(sx, sy), z0, z1);
  // Recover h on a fine lattice from the SDF's own zero: brute-force the distance to the
  // bilinear surface sampled on a fine lattice (h from points exactly on the surface).
  auto h_at = [&](double x, double y) {
    // The terrain's height is where its SDF changes sign along z: bisect.
    double lo = z0 - 1.0, hi = z1 + 1.0;
    for (int it = 0; it < 60; ++it) {
      const double m = 0.5 * (lo + hi);
      (t->sdf(Vec3(x, y, m)) < 0 ? lo : hi) = m;
    }
    return 0.5 * (lo + hi);
  };
  const int n = 240;
  std::vector<Vec3> surf;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = sx * i / n, y = sy * j / n;
      surf.emplace_back(x, y, h_at(x, y));
    }
  int violations = 0, sign_errors = 0;
  double worst = -1e300;
  for (int s = 0; s < 60; ++s) {
    const double x = rng.uniform(0.2, 0.9), y = rng.uniform(0.2, 0.7);
    const double zs = h_at(x, y);
    const Vec3 p(x, y, zs + rng.uniform(-0.06, 0.06));
    double d = 1e300;
    for (const Vec3& q : surf) d = std::min(d, (q - p).norm());
    const double f = t->sdf(p);
    sign_errors += (f < 0) != (p.z() < zs);
    // Lattice spacing ~4.6 mm: the sampled distance overestimates by < spacing / sqrt(2).
    violations += std::abs(f) > d + 1e-9;
    worst = std::max(worst, std::abs(f) - d);
  }
  CHECK(sign_errors == 0);
  CHECK(violations == 0);
  MESSAGE("bumpy heightmap: max(|f| - d_sampled) = " << worst << " m (must be <= 0)");
  SparseGrid g(Vec3(-0.1, -0.1, -0.2), Vec3(1.2, 1.0, 0.3), 0.02);
  fillGrid(g, *t);
  const FillCheck fc = bruteCompare(g, *t);
  CHECK(fc.mismatches == 0);
  CHECK(fc.uniform_in_band == 0);
}

TEST_CASE("terrain: a heightmap cliff leaves the band elsewhere exact (a pit 1.5 m deep)") {
  // Ground at z = 0 for x < 2.5 m, a pit floor at z = -1.5 m beyond: one column of image cells
  // holds the wall (a slope of 60 at 2.5 cm pixels, 300 at 0.5 cm). The band's values away
  // from the cliff are those of the plane z = 0 (or z = -1.5), exactly: beyond one pixel and
  // dx with 2.5 cm pixels (the band's square has 5 x 5 cells and is scanned), beyond two
  // blocks of the slope pyramid with 0.5 cm pixels (21 x 21 cells: read from 16-pixel blocks,
  // so up to 2 x 16 pixels off). Before the band-limited bound (Terrain::sdfColumnBand) every
  // vertex whose |z - h| exceeded 64 cells' reach took the image's steepest slope: 0.1 m
  // above the ground read 0.0017 m instead of dx = 0.05 m at 2.5 cm pixels, as if it lay on
  // the surface, and the slope estimator lost every sample in 90 of the 185 steps of a flat cut
  // starting 3 m short of the edge.
  for (const double pixel : {0.025, 0.005}) {
    CAPTURE(pixel);
    const int w = int(std::lround(5.0 / pixel)) + 1, h = int(std::lround(1.0 / pixel)) + 1;  // 5 m x 1 m
    std::string p5 = "P5 " + std::to_string(w) + " " + std::to_string(h) + " 255\n";
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) p5 += char(c * 5.0 / (w - 1) < 2.5 ? 255 : 0);
    const std::string path = tempPath("pit.pgm");
    writeFile(path, p5);
    auto t = makeHeightmapTerrain(path, Vec2(5.0, 1.0), -1.5, 0.0);
    const double dx = 0.05;
    const double reach = pixel > 0.01 ? pixel + dx : 2.0 * 16.0 * pixel + pixel;  // [m] (see above)
    SparseGrid g(Vec3(0.0, 0.0, -2.0), Vec3(5.0, 1.0, 0.5), dx);
    fillGrid(g, *t);
    const FillCheck fc = bruteCompare(g, *t);
    CHECK(fc.mismatches == 0);
    CHECK(fc.uniform_in_band == 0);
    long far = 0, exact = 0;
    for (int k = 0; k < g.dims().z(); ++k)
      for (int j = 0; j < g.dims().y(); ++j)
        for (int i = 0; i < g.dims().x(); ++i) {
          const Vec3 p = g.position(i, j, k);
          if (std::abs(p.x() - 2.5) < reach + 1e-9) continue;
          const double ground = p.x() < 2.5 ? 0.0 : -1.5;
          const float want = std::clamp(float(p.z() - ground), -float(dx), float(dx));
          ++far;
          exact += g.get(i, j, k) == want;
        }
    CHECK(far > 0);
    CHECK(exact == far);
    // Near the cliff no value exceeds the distance to the bilinear surface: in x-z the ground
    // z = 0 up to the last white pixel at 2.5 m - pixel, the wall down to (2.5, -1.5) across
    // one pixel, and the pit floor beyond.
    auto segment = [](double px, double pz, double ax, double az, double bx, double bz) {
      const double ux = bx - ax, uz = bz - az;
      const double s = std::clamp(((px - ax) * ux + (pz - az) * uz) / (ux * ux + uz * uz), 0.0, 1.0);
      return std::hypot(px - (ax + s * ux), pz - (az + s * uz));
    };
    int above = 0, near = 0;
    for (int k = 0; k < g.dims().z(); ++k)
      for (int i = 0; i < g.dims().x(); ++i) {
        const Vec3 p = g.position(i, 10, k);
        if (std::abs(p.x() - 2.5) > 0.4) continue;
        const double d = std::min({segment(p.x(), p.z(), -10.0, 0.0, 2.5 - pixel, 0.0),
                                   segment(p.x(), p.z(), 2.5 - pixel, 0.0, 2.5, -1.5),
                                   segment(p.x(), p.z(), 2.5, -1.5, 10.0, -1.5)});
        ++near;
        above += std::abs(double(g.get(i, 10, k))) > d + 1e-6;
      }
    CHECK(near > 0);
    CHECK(above == 0);
  }
}

TEST_CASE("terrain: OBJ sheet equals the plane it samples") {
  // Tilted sheet z = 0.1 + 0.25 x over [-2, 3] x [-2, 2], 10 x 8 quads, polygons as quads.
  std::string obj = "# sheet\n";
  const int nx = 10, ny = 8;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = -2.0 + 5.0 * i / nx, y = -2.0 + 4.0 * j / ny;
      obj += "v " + std::to_string(x) + " " + std::to_string(y) + " " + std::to_string(0.1 + 0.25 * x) + "\n";
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i + 1;
      obj += "f " + std::to_string(a) + " " + std::to_string(a + 1) + " " + std::to_string(a + nx + 2) + " " +
             std::to_string(a + nx + 1) + "\n";
    }
  const std::string path = tempPath("sheet.obj");
  writeFile(path, obj);
  auto t = makeMeshTerrain(path);
  TiltedPlane plane(0.1, std::atan(0.25));
  SparseGrid g(Vec3(-1, -1, -0.8), Vec3(1.5, 1, 0.9), 0.05);
  fillGrid(g, *t);
  const FillCheck fc = bruteCompare(g, *t);
  CHECK(fc.mismatches == 0);
  CHECK(fc.uniform_in_band == 0);
  double max_err = 0.0;
  for (int k = 0; k < g.dims().z(); ++k)
    for (int j = 0; j < g.dims().y(); ++j)
      for (int i = 0; i < g.dims().x(); ++i) {
        const float want = std::clamp(float(plane.sdf(g.position(i, j, k))), -0.05f, 0.05f);
        max_err = std::max(max_err, double(std::abs(g.get(i, j, k) - want)));
      }
  MESSAGE("OBJ sheet vs plane: max error " << max_err / 0.05 << " dx");
  CHECK(max_err < 1e-6 * 0.05);  // decimal text coordinates: ~1e-7 m
  CHECK_THROWS_AS(makeMeshTerrain("/nonexistent/t.obj"), Error);
}

TEST_CASE("terrain: heightmapHeaderPixels reads the size from the header only") {
  // A PGM header with comments between its numbers: its claim, once the file holds a byte
  // per sample (what the memory estimate must see before the loader allocates).
  const std::string header = "P5\n# made by hand\n300 # width\n# height next\n 200\n255\n";
  writeFile(tempPath("claim.pgm"), header + std::string(300 * 200, 'a'));
  CHECK(heightmapHeaderPixels(tempPath("claim.pgm")) == 6.0e4);
  // Claims the loader refuses before allocating are 0 (its message then names the fault):
  // data missing, more than 4e8 pixels, a PNG claiming more than 1100 pixels per byte.
  writeFile(tempPath("claim.pgm"), header + std::string(300 * 199, 'a'));
  CHECK(heightmapHeaderPixels(tempPath("claim.pgm")) == 0.0);
  writeFile(tempPath("claim.pgm"), "P5\n20000 20000\n255\n");
  CHECK(heightmapHeaderPixels(tempPath("claim.pgm")) == 0.0);
  writeFile(tempPath("ascii.pgm"), "P2 3 4 3\n0 0 0 1 1 1 2 2 2 3 3 3\n");
  CHECK(heightmapHeaderPixels(tempPath("ascii.pgm")) == 12.0);
  // A comment of 100 kB before the height (the loader takes it).
  const std::string long_comment = "P2 3 #" + std::string(100000, 'c') + "\n4 3\n0 0 0 1 1 1 2 2 2 3 3 3\n";
  writeFile(tempPath("ascii.pgm"), long_comment);
  CHECK(heightmapHeaderPixels(tempPath("ascii.pgm")) == 12.0);
  CHECK_NOTHROW(makeHeightmapTerrain(tempPath("ascii.pgm"), Vec2(1, 1), 0, 1));
  // Leading zeros, however many (a fuzzer's find: a 12-digit cap read 0 x 0).
  writeFile(tempPath("ascii.pgm"), "P2 " + std::string(40, '0') + "3 4 3\n0 0 0 1 1 1 2 2 2 3 3 3\n");
  CHECK(heightmapHeaderPixels(tempPath("ascii.pgm")) == 12.0);
  CHECK_NOTHROW(makeHeightmapTerrain(tempPath("ascii.pgm"), Vec2(1, 1), 0, 1));
  // A PNG: the IHDR's size, as the decoder reads it.
  const int W = 300, H = 200;
  std::vector<unsigned char> px(size_t(W) * H, 7);
  const std::string png = tempPath("size.png");
  REQUIRE(stbi_write_png(png.c_str(), W, H, 1, px.data(), W) != 0);
  CHECK(heightmapHeaderPixels(png) == double(W) * H);
  {  // The same file claiming 20000 x 20000 (IHDR width and height, big-endian at bytes 16, 20).
    std::ifstream in(png, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    REQUIRE(bytes.size() > 24);
    REQUIRE(bytes.size() * 1100 < 20000.0 * 20000.0);
    for (int at : {16, 20}) {
      const uint32_t v = 20000;
      for (int b = 0; b < 4; ++b) bytes[size_t(at + b)] = char((v >> (24 - 8 * b)) & 255);
    }
    writeFile(tempPath("claim.png"), bytes);
    CHECK(heightmapHeaderPixels(tempPath("claim.png")) == 0.0);
  }
  // Not an image, no size, no file: 0 (the loader says why).
  writeFile(tempPath("junk2.png"), "not an image");
  CHECK(heightmapHeaderPixels(tempPath("junk2.png")) == 0.0);
  writeFile(tempPath("nosize.pgm"), "P5\n# only a comment\n");
  CHECK(heightmapHeaderPixels(tempPath("nosize.pgm")) == 0.0);
  CHECK(heightmapHeaderPixels("/nonexistent/h.png") == 0.0);
}

TEST_CASE("obj: countObj counts the vertices and triangles parseObj reads") {
  // Records parseObj reads: vertices with colours, a quad and a pentagon (fan-triangulated),
  // corners with texture and normal indices, a face continued over a backslash, CRLF line
  // ends, comments and records it ignores (vt, vn, g, usemtl, l).
  const std::string text =
      "# header\r\nv 0 0 0\r\nv 1 0 0 0.5 0.5 0.5\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\n"
      "vt 0 0\nvn 0 0 1\ng part\nusemtl grey\nl 1 2\n"
      "f 1 2 3 4\n"
      "f 1/1/1 2/1/1 3//1 5/1 4\n"
      "f 1 2 \\\n 3\n"
      "fo 1 2 3\n"
      "  f\t2 3 4\n"
      "\vv 0 0\f1\n"  // every blank of isspace() separates words (a fuzzer's find)
      "g a\\# not continued: the line ends in 'b' (a fuzzer's find) b\n"
      "v 2 2 2\n";
  const std::string path = tempPath("count.obj");
  writeFile(path, text);
  std::istringstream in(text);
  const ObjMesh mesh = parseObj(in, "count.obj");
  const ObjCounts c = countObj(path);
  CHECK(c.readable);
  CHECK(c.vertices == double(mesh.vertices.size()));    // 7
  CHECK(c.triangles == double(mesh.triangles.size()));  // 2 + 3 + 1 + 1
  CHECK(mesh.triangles.size() == 7);
  // A comment after a face's corners is not counted; a backslash inside a word (which
  // parseObj refuses) counts as a separator: more, never less.
  writeFile(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 # one triangle, 4 5 6\n");
  CHECK(countObj(path).triangles == 1.0);
  writeFile(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\\3 3\n");
  CHECK(countObj(path).triangles == 2.0);
  // One line of 200,000 corners (a hostile fan): counted without reading the line whole.
  std::string fan = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf";
  for (int i = 0; i < 100000; ++i) fan += " 1 2";
  writeFile(path, fan);
  CHECK(countObj(path).triangles == 199998.0);
  CHECK_FALSE(countObj("/nonexistent/t.obj").readable);
}
