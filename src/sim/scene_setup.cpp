#include "sim/scene_setup.h"

#include "core/error.h"

namespace terracut {

std::unique_ptr<Terrain> makeTerrain(const TerrainConfig& c, const GridConfig* grid) {
  if (c.type == "plane") return makePlaneTerrain(c.height);
  if (c.type == "dome") return makeDomeTerrain(c.height, c.center, c.radius, c.dome_height);
  if (c.type == "heightmap") return makeHeightmapTerrain(c.path, c.size, c.height_range.x(), c.height_range.y());
  if (c.type == "mesh") {
    if (!grid) return makeMeshTerrain(c.path);
    Aabb box;
    box.extend(grid->min);
    box.extend(grid->max);
    return makeMeshTerrain(c.path, &box);
  }
  throw SceneError("terrain.type", "unknown terrain type '" + c.type + "'");
}

std::unique_ptr<ToolShape> makeTool(const ToolShapeConfig& c) {
  if (c.type == "plate") return makePlateTool(c.width, c.length, c.thickness);
  if (c.type == "box") return makeBoxTool(c.box_min, c.box_max);
  if (c.type == "mesh") return makeMeshTool(c.path);
  throw SceneError("tool.shape.type", "unknown tool shape '" + c.type + "'");
}

}  // namespace terracut
