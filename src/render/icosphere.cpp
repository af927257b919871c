#include "render/icosphere.h"

#include <cmath>
#include <map>
#include <utility>

#include "core/error.h"

namespace terracut {

TriangleMesh icosphere(int subdivisions) {
  if (subdivisions < 0 || subdivisions > 6)
    throw Error("icosphere: subdivisions must be in 0..6, got " + std::to_string(subdivisions));
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;  // golden ratio: the icosahedron's corners
  TriangleMesh m;
  m.positions = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                 {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : m.positions) p.normalize();
  m.indices = {0, 11, 5, 0, 5,  1,  0,  1,  7,  0,  7, 10, 0, 10, 11, 1, 5, 9, 5, 11,
               4, 11, 10, 2, 10, 7, 6,  7,  1,  8,  3,  9, 4, 3,  4,  2, 3, 2, 6, 3,
               6, 8,  3,  8, 9,  4, 9,  5,  2,  4,  11, 6, 2, 10, 8,  6, 7, 9, 8, 1};
  for (int level = 0; level < subdivisions; ++level) {
    // Split every edge once: the midpoint of an edge shared by two triangles is one vertex.
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoint;
    auto mid = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      const uint32_t id = static_cast<uint32_t>(m.positions.size());
      m.positions.push_back((m.positions[a] + m.positions[b]).normalized());
      midpoint.emplace(key, id);
      return id;
    };
    std::vector<uint32_t> next;
    next.reserve(m.indices.size() * 4);
    for (size_t i = 0; i < m.indices.size(); i += 3) {
      const uint32_t a = m.indices[i], b = m.indices[i + 1], c = m.indices[i + 2];
      const uint32_t ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      next.insert(next.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    m.indices = std::move(next);
  }
  m.normals = m.positions;
  return m;
}

}  // namespace terracut
