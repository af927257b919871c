// Builds the models a scene asks for: the terrain, the tool shape.
#pragma once

#include <memory>

#include "levelset/grid_config.h"
#include "levelset/terrain.h"
#include "levelset/tool_shape.h"
#include "levelset/terrain_config.h"
#include "levelset/tool_shape_config.h"

namespace terracut {

/// The terrain of `config`; a mesh terrain given as an open sheet must cover `grid`'s x-y
/// extent when `grid` is given.
std::unique_ptr<Terrain> makeTerrain(const TerrainConfig& config, const GridConfig* grid = nullptr);
std::unique_ptr<ToolShape> makeTool(const ToolShapeConfig& config);

}  // namespace terracut
