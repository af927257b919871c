// Configuration of the tool geometry (keys tool.shape.*, docs/scene_keys.md): one of three
// shapes, each with only its own fields.
#pragma once

#include <string>
#include <variant>

#include "core/types.h"

namespace terracut {

/// The box x in [-width/2, width/2], y in [0, length], z in [-thickness, 0] (local).
struct PlateShape {
  double width = 5.0;                  ///< [m]
  double length = 2.5;                 ///< from the cutting edge up the tool [m]
  double thickness = 0.05;             ///< behind the cutting face [m]
};

/// An axis-aligned box in local coordinates.
struct BoxShape {
  Vec3 min = Vec3(-2.5, 0, -0.05);     ///< local lower corner [m]
  Vec3 max = Vec3(2.5, 2.5, 0);        ///< local upper corner [m]
};

/// A closed OBJ mesh in local coordinates.
struct MeshShape {
  std::string path;                    ///< OBJ, absolute after loading
};

enum class ToolShapeType { Plate, Box, Mesh };  ///< the variant's index, in this order

struct ToolShapeConfig {
  std::variant<PlateShape, BoxShape, MeshShape> shape = PlateShape{};

  ToolShapeType type() const { return static_cast<ToolShapeType>(shape.index()); }
  const PlateShape* plate() const { return std::get_if<PlateShape>(&shape); }
  const BoxShape* box() const { return std::get_if<BoxShape>(&shape); }
  const MeshShape* mesh() const { return std::get_if<MeshShape>(&shape); }
};

}  // namespace terracut
