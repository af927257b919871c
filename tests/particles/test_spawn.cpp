// Spawn spots (src/particles/spawn.*): the candidate centres over a wedge's surface line,
// by construction (layer heights, spacing, order), and the soil tests against a plane.
#include <doctest/doctest.h>

#include <cmath>

#include "levelset/terrain.h"
#include "particles/spawn.h"

using namespace terracut;

TEST_CASE("candidates sit in layers of height r + g + k (2r + g) above the line, r apart along it") {
  SliceRecord s;
  s.active = true;
  s.line_a = Vec3(1, 0, 0);
  s.line_b = Vec3(2, 0, 0);  // 1 m along +x, flat
  const double r = 0.1, gap = 0.01;
  const auto c = spawnCandidates(s, r, gap, 3, Vec3(0, 0, 1));
  // Per layer: t = r, 2r, ..., 1 m: 10 spots.
  REQUIRE(c.size() == 30);
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 10; ++i) {
      const Vec3& p = c[size_t(k * 10 + i)];
      CHECK(std::abs(p.x() - (1.0 + (i + 1) * r)) < 1e-12);
      CHECK(p.y() == 0.0);
      CHECK(std::abs(p.z() - (r + gap + k * (2 * r + gap))) < 1e-12);
    }
  }
}

TEST_CASE("a tiny radius: at most kMaxSpawnCandidates candidates, the first ones in order") {
  // r = 1e-9 m over a 1 m line asked for 10^9 spots per layer (12.6 GB before a run failed).
  SliceRecord s;
  s.active = true;
  s.line_a = Vec3(1, 0, 0);
  s.line_b = Vec3(2, 0, 0);
  const double r = 1e-9;
  const auto c = spawnCandidates(s, r, 0.0, 3, Vec3(0, 0, 1));
  REQUIRE(c.size() == kMaxSpawnCandidates);
  CHECK(std::abs(c.front().x() - (1.0 + r)) < 1e-15);
  CHECK(std::abs(c.back().z() - r) < 1e-15);  // all in the first layer
  // A radius below the line's round-off (t += r leaves t as it is) ends too.
  CHECK(spawnCandidates(s, 1e-20, 0.0, 1, Vec3(0, 0, 1)).size() == kMaxSpawnCandidates);
}

TEST_CASE("a sloping line: the layer offset is along the line's upward normal") {
  SliceRecord s;
  s.active = true;
  const double a = 30.0 * M_PI / 180.0;
  s.line_a = Vec3(0, 0, 0);
  s.line_b = Vec3(std::cos(a), 0, std::sin(a));
  const auto c = spawnCandidates(s, 0.2, 0.0, 1, Vec3(0, 0, 1));
  REQUIRE(!c.empty());
  const Vec3 n(-std::sin(a), 0, std::cos(a));
  // The first spot: r along the line, r above it.
  CHECK((c[0] - (0.2 * Vec3(std::cos(a), 0, std::sin(a)) + 0.2 * n)).norm() < 1e-12);
}

TEST_CASE("an edge slice's candidates sit over its clipped strip, strip_offset along w from the mid-plane") {
  // The slice's mid-plane is y = 0.75 (the unclipped strip [0.5, 1.0]); the blade's side is at
  // y = 0.51, so the strip is [0.5, 0.51]: width 0.01, offset -0.245 along w = u x h = +y.
  SliceRecord s;
  s.active = true;
  s.line_a = Vec3(1, 0.75, 0);
  s.line_b = Vec3(2, 0.75, 0);
  s.h_axis = Vec3(1, 0, 0);
  s.u_axis = Vec3(0, 0, 1);
  s.width = 0.01;
  s.strip_offset = -0.245;
  const auto c = spawnCandidates(s, 0.1, 0.0, 2, Vec3(0, 0, 1));
  REQUIRE(!c.empty());
  for (const Vec3& p : c) CHECK(std::abs(p.y() - 0.505) < 1e-12);
  // An interior slice (offset 0) keeps its mid-plane.
  s.width = 0.5;
  s.strip_offset = 0.0;
  for (const Vec3& p : spawnCandidates(s, 0.1, 0.0, 1, Vec3(0, 0, 1))) CHECK(p.y() == 0.75);
}

TEST_CASE("no candidates for an inactive slice, a degenerate or a vertical line") {
  SliceRecord s;
  s.line_a = Vec3(0, 0, 0);
  s.line_b = Vec3(1, 0, 0);
  CHECK(spawnCandidates(s, 0.1, 0.0, 2, Vec3(0, 0, 1)).empty());  // inactive
  s.active = true;
  s.line_b = s.line_a;
  CHECK(spawnCandidates(s, 0.1, 0.0, 2, Vec3(0, 0, 1)).empty());
  s.line_b = Vec3(0, 0, 1);
  CHECK(spawnCandidates(s, 0.1, 0.0, 2, Vec3(0, 0, 1)).empty());
  // A short line still gets spots up to 2 r from its start.
  s.line_b = Vec3(0.05, 0, 0);
  CHECK(spawnCandidates(s, 0.1, 0.0, 1, Vec3(0, 0, 1)).size() == 2);
}

TEST_CASE("sampleGrid is the plane's signed distance in the band, clearOfSoil is its sign test") {
  SparseGrid g(Vec3(-1, -1, -1), Vec3(1, 1, 1), 0.1);
  fillGrid(g, *makePlaneTerrain(0.0));
  // Trilinear interpolation of a linear function is exact (float storage aside).
  CHECK(std::abs(sampleGrid(g, Vec3(0.23, -0.41, 0.037)) - 0.037) < 1e-6);
  CHECK(std::abs(sampleGrid(g, Vec3(0.5, 0.5, -0.062)) + 0.062) < 1e-6);
  CHECK(clearOfSoil(g, Vec3(0, 0, 0.15), 0.1));    // lowest test point 5 cm above
  CHECK(!clearOfSoil(g, Vec3(0, 0, 0.08), 0.1));   // lowest test point 2 cm below
}
