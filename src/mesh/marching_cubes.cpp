// Marching cubes case tables and the single-cell polygonizer (Lorensen & Cline 1987).
//
// The triangle table is not typed in: it is derived at compile time from one rule per cube
// face, which is what makes the surface crack-free. Each face of a cell is shared with one
// neighbour, and both cells see the same four corner signs there, so a table whose face
// contours depend only on those four signs gives identical seams on both sides:
//   - a face with two sign changes gets one contour segment between them;
//   - an ambiguous face (two sign changes on each diagonal, the "checkerboard" face of the
//     classic 15-case table) gets two segments that cut off the two soil corners, i.e. soil
//     never connects across a face diagonal while air does. This is a sign-only face rule
//     (the asymptotic decider of Nielson & Hamann 1991 would look at the values); for one
//     ambiguous face it matches the usual 256-case table (Bourke's case 5: two triangles).
// The face segments join into closed loops around the cell boundary (every sign-changing
// edge lies on two faces, ending one segment and starting the next); each loop is
// triangulated without chords across a cube face (see triangulate()), as a fan from its
// lowest edge where that is possible. Segments are oriented so that, seen from
// outside the cube, the soil corner lies to the right of the direction of travel: the loops,
// and hence the triangles, then run counter-clockwise seen from the air.
#include "mesh/marching_cubes.h"

namespace terracut {

namespace detail {
namespace {

struct Tables {
  std::array<std::array<uint8_t, 2>, 12> edge_corners{};
  std::array<uint16_t, 256> edge_mask{};
  std::array<std::array<int8_t, 16>, 256> triangles{};
};

// Corner c at doubled integer coordinates (0 or 2 per axis) so that edge midpoints are
// integers (1) and the orientation test is exact.
constexpr std::array<int, 3> corner2(int c) { return {2 * (c & 1), 2 * ((c >> 1) & 1), 2 * ((c >> 2) & 1)}; }

struct Loop {
  int edge[12];  ///< cube edges in travel order
  int len = 0;
};

// Triangulate the chain loop[i..j] whose closing side (i, j) is already a side or an accepted
// diagonal. A diagonal may not join two vertices on one cube face: such a chord lies in the
// face, and the neighbour across an ambiguous face may draw the same chord, which would make
// four triangles share one edge. Tries the ear (i, j - 1, j) first, so a fan from the loop's
// first vertex is kept whenever it is valid. Triangles keep the loop's orientation.
constexpr bool triangulate(const Loop& loop, int i, int j, const bool (&share)[12][12], int8_t* out, int& count) {
  if (j - i < 2) return true;
  for (int k = j - 1; k > i; --k) {
    if (k - i > 1 && share[loop.edge[i]][loop.edge[k]]) continue;
    if (j - k > 1 && share[loop.edge[k]][loop.edge[j]]) continue;
    const int saved = count;
    if (count + 3 > 15) return false;
    out[count++] = int8_t(loop.edge[i]);
    out[count++] = int8_t(loop.edge[k]);
    out[count++] = int8_t(loop.edge[j]);
    if (triangulate(loop, i, k, share, out, count) && triangulate(loop, k, j, share, out, count)) return true;
    count = saved;
  }
  return false;
}

constexpr Tables buildTables() {
  Tables t{};
  // Edges: 0-3 along x with lower corners 0, 2, 4, 6; 4-7 along y from 0, 1, 4, 5;
  // 8-11 along z from 0, 1, 2, 3.
  constexpr int kLower[12] = {0, 2, 4, 6, 0, 1, 4, 5, 0, 1, 2, 3};
  for (int e = 0; e < 12; ++e) {
    t.edge_corners[e][0] = uint8_t(kLower[e]);
    t.edge_corners[e][1] = uint8_t(kLower[e] + (1 << (e / 4)));
  }
  auto edgeOf = [&](int a, int b) {
    for (int e = 0; e < 12; ++e) {
      if ((t.edge_corners[e][0] == a && t.edge_corners[e][1] == b) ||
          (t.edge_corners[e][0] == b && t.edge_corners[e][1] == a))
        return e;
    }
    throw "marching cubes: corners not adjacent";  // compile-time error only
  };
  // Faces: four corners in cyclic order and the outward normal.
  constexpr int kFace[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                               {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  constexpr int kNormal[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
  bool share[12][12] = {};  // two edges lie on a common face
  for (int f = 0; f < 6; ++f)
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b)
        share[edgeOf(kFace[f][a], kFace[f][(a + 1) % 4])][edgeOf(kFace[f][b], kFace[f][(b + 1) % 4])] = true;

  for (int mask = 0; mask < 256; ++mask) {
    for (int e = 0; e < 12; ++e) {
      const bool a = (mask >> t.edge_corners[e][0]) & 1, b = (mask >> t.edge_corners[e][1]) & 1;
      if (a != b) t.edge_mask[mask] = uint16_t(t.edge_mask[mask] | (1u << e));
    }
    int next[12];
    for (int& n : next) n = -1;
    // Orient the segment between edges ea and eb on face f so that corner `soil` lies to the
    // right seen from outside: ((Q - P) x (S - P)) . n < 0 for travel P -> Q.
    auto addSegment = [&](int f, int ea, int eb, int soil) {
      std::array<int, 3> p{}, q{};
      const auto pa0 = corner2(t.edge_corners[ea][0]), pa1 = corner2(t.edge_corners[ea][1]);
      const auto pb0 = corner2(t.edge_corners[eb][0]), pb1 = corner2(t.edge_corners[eb][1]);
      for (int i = 0; i < 3; ++i) {
        p[i] = (pa0[i] + pa1[i]) / 2;
        q[i] = (pb0[i] + pb1[i]) / 2;
      }
      const auto s = corner2(soil);
      const int u[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
      const int v[3] = {s[0] - p[0], s[1] - p[1], s[2] - p[2]};
      const int c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
      const int d = c[0] * kNormal[f][0] + c[1] * kNormal[f][1] + c[2] * kNormal[f][2];
      if (d == 0) throw "marching cubes: degenerate face segment";
      const int from = d < 0 ? ea : eb, to = d < 0 ? eb : ea;
      if (next[from] != -1) throw "marching cubes: edge starts two segments";
      next[from] = to;
    };
    for (int f = 0; f < 6; ++f) {
      bool in[4] = {};
      int edges[4] = {};
      int crossings = 0;
      for (int k = 0; k < 4; ++k) {
        in[k] = (mask >> kFace[f][k]) & 1;
        edges[k] = edgeOf(kFace[f][k], kFace[f][(k + 1) % 4]);  // between corner k and k+1
      }
      for (int k = 0; k < 4; ++k) crossings += in[k] != in[(k + 1) % 4];
      if (crossings == 2) {
        int ea = -1, eb = -1, soil = -1;
        for (int k = 0; k < 4; ++k) {
          if (in[k] != in[(k + 1) % 4]) (ea < 0 ? ea : eb) = edges[k];
          if (in[k] && soil < 0) soil = kFace[f][k];
        }
        addSegment(f, ea, eb, soil);
      } else if (crossings == 4) {
        // Ambiguous face: cut off each soil corner (soil is separated across the diagonal).
        for (int k = 0; k < 4; ++k) {
          if (in[k]) addSegment(f, edges[(k + 3) % 4], edges[k], kFace[f][k]);
        }
      }
    }
    // Chain the segments into loops and triangulate each loop.
    bool used[12] = {};
    int n = 0;
    for (int start = 0; start < 12; ++start) {
      if (!((t.edge_mask[mask] >> start) & 1) || used[start]) continue;
      Loop loop{};
      for (int e = start; !used[e]; e = next[e]) {
        if (next[e] < 0) throw "marching cubes: open contour";
        used[e] = true;
        loop.edge[loop.len++] = e;
      }
      int8_t out[15] = {};
      int count = 0;
      if (!triangulate(loop, 0, loop.len - 1, share, out, count)) throw "marching cubes: no chord-free triangulation";
      if (n + count > 15) throw "marching cubes: more than 5 triangles";
      for (int i = 0; i < count; ++i) t.triangles[mask][n++] = out[i];
    }
    for (int i = n; i < 16; ++i) t.triangles[mask][i] = -1;
  }
  return t;
}

constexpr Tables kTables = buildTables();

}  // namespace

const std::array<std::array<uint8_t, 2>, 12> kMcEdgeCorners = kTables.edge_corners;
const std::array<uint16_t, 256> kMcEdgeMask = kTables.edge_mask;
const std::array<std::array<int8_t, 16>, 256> kMcTriangles = kTables.triangles;

}  // namespace detail

int polygonizeCell(const std::array<float, 8>& values, const Vec3& origin, double dx,
                   std::array<std::array<Vec3, 3>, 5>& triangles) {
  const int mask = cellMask(values);
  if (mask == 0 || mask == 255) return 0;
  const uint16_t edges = detail::kMcEdgeMask[mask];
  std::array<Vec3, 12> p;
  for (int e = 0; e < 12; ++e) {
    if (!((edges >> e) & 1)) continue;
    // Interpolate from the lower corner along the positive axis, so that the two cells sharing
    // an edge compute the same crossing parameter.
    const int a = detail::kMcEdgeCorners[e][0];
    const float va = values[a], vb = values[detail::kMcEdgeCorners[e][1]];
    const double s = double(va / (va - vb));  // in [0, 1]: one value < 0, the other >= 0
    Vec3 offset((a & 1), (a >> 1) & 1, (a >> 2) & 1);
    offset[e / 4] += s;
    p[e] = origin + dx * offset;
  }
  const auto& tri = detail::kMcTriangles[mask];
  int n = 0;
  for (; n < 5 && tri[3 * n] >= 0; ++n) {
    for (int v = 0; v < 3; ++v) triangles[n][v] = p[tri[3 * n + v]];
  }
  return n;
}

Vec3 cellSurfacePoint(const std::array<float, 8>& values, const Vec3& origin, double dx) {
  const uint16_t edges = detail::kMcEdgeMask[size_t(cellMask(values))];
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (int e = 0; e < 12; ++e) {
    if (!((edges >> e) & 1)) continue;
    const int a = detail::kMcEdgeCorners[size_t(e)][0];
    // The difference of two floats is exact in double, so the crossing t and the one seen
    // from the upper corner, 1 - t, are each rounded once.
    const double va = values[size_t(a)], vb = values[detail::kMcEdgeCorners[size_t(e)][1]];
    Vec3 offset((a & 1), (a >> 1) & 1, (a >> 2) & 1);
    offset[e / 4] += va / (va - vb);  // in [0, 1]: one value < 0, the other >= 0
    sum += offset;
    ++n;
  }
  return n > 0 ? Vec3(origin + dx * (sum / n)) : Vec3(origin + Vec3::Constant(0.5 * dx));
}

}  // namespace terracut
