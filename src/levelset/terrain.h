// Initial soil surface f_{s,0}: analytic terrains and triangle meshes, written into the
// sparse grid (only blocks near the surface are stored densely).
#pragma once

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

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
  /// sdf() at the n points (x, y, z[k]), written to out[k]; must be bit-identical to n calls
  /// of sdf(). Heightfield terrains override it to evaluate the height once per column
  /// (fillGrid fills blocks column by column).
  virtual void sdfColumn(double x, double y, const double* z, int n, double* out) const {
    for (int k = 0; k < n; ++k) out[k] = sdf(Vec3(x, y, z[k]));
  }
  /// What the grid stores (fillGrid): the signed distance clamped to [-band, band], as
  /// sdfColumn() and a clamp give it, at the n points (x, y, z[k]) [m]. A terrain whose lower
  /// bound at p looks at a neighbourhood as wide as |sdf| (the heightmap's slope bound) may
  /// look only as far as `band` instead: the clamped distance needs no more, and a steep
  /// feature farther away then does not shrink the values in the band (docs/model.md
  /// section 1, "Heightmaps"). Same sign as sdf(), magnitude at most min(|distance|, band).
  virtual void sdfColumnBand(double x, double y, const double* z, int n, double band, double* out) const {
    sdfColumn(x, y, z, n, out);
    for (int k = 0; k < n; ++k) out[k] = std::clamp(out[k], -band, band);
  }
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
/// The pixel count a heightmap image's header claims (PGM P2/P5 or PNG), from its header only,
/// without decoding: for the memory estimate before the image is loaded. 0 when
/// the file cannot be read, its header is not recognised, or the loader would refuse the
/// claim before allocating (more than 4e8 pixels, or more than the file's bytes can hold: a
/// byte per PGM sample, 1100 pixels per PNG byte); the loader then reports why.
double heightmapHeaderPixels(const std::string& path);
/// Soil inside (below) a triangle mesh, OBJ, signed distance by angle-weighted pseudonormals
/// (Baerentzen & Aanaes 2002). An open terrain sheet is treated as the boundary of the soil
/// below it.
/// An OBJ terrain: a closed outward solid, or an open upward sheet covering `grid`'s x-y
/// extent when given (levelset/mesh_validity.h); anything else throws Error with the reason.
std::unique_ptr<Terrain> makeMeshTerrain(const std::string& obj_path, const Aabb* grid = nullptr);

/// One plane wave of relief: amplitude * cos(k . (x, y) + phase).
struct SineWave {
  double amplitude = 0.0;          ///< [m]
  Vec2 wavevector = Vec2::Zero();  ///< k = 2 pi / wavelength * direction [rad/m]
  double phase = 0.0;              ///< [rad]
};
/// Soil below z = height + sum_i a_i cos(k_i . (x, y) + phase_i): smooth analytic relief for
/// benchmarks and tests (the site of bench/bench_site.cpp). The SDF is a rigorous lower
/// bound on |distance| with the exact sign, first-order accurate near the surface
/// ((z - h) / sqrt(1 + |grad h|^2) up to a curvature term, see terrain.cpp).
std::unique_ptr<Terrain> makeSineTerrain(double height, std::vector<SineWave> waves);

/// Fill the grid with the clamped signed distance of the terrain, on 2 threads (the result
/// does not depend on the thread count: every block is computed independently).
void fillGrid(SparseGrid& grid, const Terrain& terrain);
/// Same with an explicit thread count (>= 1).
void fillGrid(SparseGrid& grid, const Terrain& terrain, int threads);

}  // namespace terracut
