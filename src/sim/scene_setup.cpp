#include "sim/scene_setup.h"

#include <type_traits>

#include "levelset/sparse_grid.h"

namespace terracut {

std::unique_ptr<Terrain> makeTerrain(const TerrainConfig& c, const GridConfig* grid) {
  switch (c.type) {
    case TerrainType::Plane: return makePlaneTerrain(c.height);
    case TerrainType::Dome: return makeDomeTerrain(c.height, c.center, c.radius, c.dome_height);
    case TerrainType::Heightmap:
      return makeHeightmapTerrain(c.path, c.size, c.height_range.x(), c.height_range.y());
    case TerrainType::Mesh: {
      if (!grid) return makeMeshTerrain(c.path);
      // The region the grid's vertices cover: its last vertex reaches grid.max, or up to a
      // cell beyond it (SparseGrid::vertexCount); an open sheet must cover every vertex.
      Aabb box;
      box.extend(grid->min);
      Vec3 hi;
      for (int a = 0; a < 3; ++a)
        hi[a] = grid->min[a] + (SparseGrid::vertexCount(grid->max[a] - grid->min[a], grid->dx) - 1.0) * grid->dx;
      box.extend(hi.cwiseMax(grid->max));
      return makeMeshTerrain(c.path, &box);
    }
  }
  return nullptr;  // unreachable: every enumerator is handled above
}

std::unique_ptr<ToolShape> makeTool(const ToolShapeConfig& c) {
  return std::visit(
      [](const auto& s) -> std::unique_ptr<ToolShape> {
        using T = std::decay_t<decltype(s)>;
        if constexpr (std::is_same_v<T, PlateShape>) {
          return makePlateTool(s.width, s.length, s.thickness);
        } else if constexpr (std::is_same_v<T, BoxShape>) {
          return makeBoxTool(s.min, s.max);
        } else if constexpr (std::is_same_v<T, BucketShape>) {
          return makeBucketTool(s.width, s.length, s.height, s.thickness);
        } else {
          return makeMeshTool(s.path);
        }
      },
      c.shape);
}

}  // namespace terracut
