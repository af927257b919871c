// Builds the models a scene asks for: the terrain, the tool shape.
#pragma once

#include <memory>

#include "levelset/terrain.h"
#include "levelset/tool_shape.h"
#include "levelset/terrain_config.h"
#include "levelset/tool_shape_config.h"

namespace terracut {

std::unique_ptr<Terrain> makeTerrain(const TerrainConfig& config);
std::unique_ptr<ToolShape> makeTool(const ToolShapeConfig& config);

}  // namespace terracut
