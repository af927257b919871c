// Wavefront OBJ reading for terrain sheets and tool meshes: only geometry (`v` and `f`
// lines) is read; every other record (vt, vn, g, o, s, usemtl, mtllib, l, ...) is ignored.
// Polygons are fan-triangulated (v0, vi, vi+1), which is exact for the convex, planar faces
// that CAD and terrain exporters write. Face corners may be written `a`, `a/b`, `a//c` or
// `a/b/c`; only the position index a is used. Indices are 1-based; negative indices count
// back from the last vertex defined so far (OBJ specification). A trailing backslash
// continues a line.
#pragma once

#include <istream>
#include <string>
#include <vector>

#include "core/types.h"

namespace terracut {

struct ObjMesh {
  std::vector<Vec3> vertices;              ///< positions [m] (the file's units are taken as metres)
  std::vector<Eigen::Vector3i> triangles;  ///< 0-based vertex indices, counter-clockwise = outward
};

/// Read an OBJ file. Throws terracut::Error naming the file and line on malformed input
/// (bad numbers, index 0 or out of range, faces with fewer than 3 corners) and when the file
/// cannot be opened or holds no triangle.
ObjMesh loadObj(const std::string& path);

/// What an OBJ file holds, counted in one streaming pass without storing it: for the memory
/// estimate before the mesh is loaded (sim/memory_estimate.h): every `v` record, and for
/// every `f` record its corners minus 2 triangles. For what parseObj reads the counts are
/// its own; where they could differ (a backslash inside a word, a comment ending in a
/// backslash) they count more, never less.
struct ObjCounts {
  double vertices = 0.0;
  double triangles = 0.0;
  bool readable = false;  ///< the file could be opened
};
ObjCounts countObj(const std::string& path);

/// Same, from a stream; `name` is used in error messages in place of the file name.
ObjMesh parseObj(std::istream& in, const std::string& name);

}  // namespace terracut
