// Initial soil surface f_{s,0}: analytic terrains and triangle meshes, written into the
// sparse grid (only blocks near the surface are stored densely).
#pragma once

#include <memory>
#include <string>

#include "core/types.h"
#include "levelset/sparse_grid.h"

namespace terracut {

class Terrain {
 public:
  virtual ~Terrain() = default;
  /// Signed distance [m] to the soil surface (negative inside soil). Must be exact or a
  /// lower bound on |distance| with the right sign (1-Lipschitz): the grid fill relies on it
  /// to classify whole blocks as uniform.
  virtual double sdf(const Vec3& p) const = 0;
};

/// Soil below z = height.
std::unique_ptr<Terrain> makePlaneTerrain(double height);
/// Plane at `height` plus a spherical cap of base radius `radius` and height `dome_height`
/// centred at `center` (x, y).
std::unique_ptr<Terrain> makeDomeTerrain(double height, const Vec2& center, double radius,
                                         double dome_height);
/// Soil below a heightmap image (PNG/PGM, grey levels mapped to [z0, z1]) covering
/// [0, size.x] x [0, size.y] in world x, y, bilinear between pixels.
std::unique_ptr<Terrain> makeHeightmapTerrain(const std::string& path, const Vec2& size,
                                              double z0, double z1);
/// Soil inside (below) a triangle mesh, OBJ, signed distance by angle-weighted pseudonormals
/// (Baerentzen & Aanaes 2002). An open terrain sheet is treated as the boundary of the soil
/// below it.
std::unique_ptr<Terrain> makeMeshTerrain(const std::string& obj_path);

/// Fill the grid with the clamped signed distance of the terrain.
void fillGrid(SparseGrid& grid, const Terrain& terrain);

}  // namespace terracut
