// Configuration of the tool geometry (keys tool.shape.*, docs/scene_keys.md): one of four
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

/// An open bucket of plates (docs/model.md section 10): the floor is the plate x in
/// [-width/2, width/2], y in [0, length], z in [-thickness, 0] (its inner face z = 0 is the
/// cutting face), a back wall across y in [length - thickness, length] and two side walls
/// across x in [-width/2, -width/2 + thickness] and [width/2 - thickness, width/2], both up to
/// z = height. Open at the lip (y = 0) and towards +z. Its cavity holds the carried soil.
/// The defaults of the keys it shares with the plate are the plate's (one default per key).
struct BucketShape {
  double width = 5.0;                  ///< outer, local x [m]
  double length = 2.5;                 ///< floor from the cutting edge to the back wall's back (local y) [m]
  double height = 1.0;                 ///< walls above the floor's inner face (local z) [m]
  double thickness = 0.05;             ///< of every plate [m]
};

enum class ToolShapeType { Plate, Box, Mesh, Bucket };  ///< the variant's index, in this order

struct ToolShapeConfig {
  std::variant<PlateShape, BoxShape, MeshShape, BucketShape> shape = PlateShape{};

  ToolShapeType type() const { return static_cast<ToolShapeType>(shape.index()); }
  const PlateShape* plate() const { return std::get_if<PlateShape>(&shape); }
  const BoxShape* box() const { return std::get_if<BoxShape>(&shape); }
  const MeshShape* mesh() const { return std::get_if<MeshShape>(&shape); }
  const BucketShape* bucket() const { return std::get_if<BucketShape>(&shape); }
};

}  // namespace terracut
