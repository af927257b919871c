#include "levelset/terrain.h"

#include "levelset/mesh_validity.h"

#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <exception>
#include <fstream>
#include <iterator>
#include <thread>

#include "core/error.h"
#include "core/png_header.h"
#include "levelset/mesh_sdf.h"
#include "levelset/obj_loader.h"

namespace terracut {

namespace {

// ---- analytic terrains ---------------------------------------------------------------

class PlaneTerrain final : public Terrain {
 public:
  explicit PlaneTerrain(double h) : h_(h) {}
  double sdf(const Vec3& p) const override { return p.z() - h_; }  // exact

 private:
  double h_;  ///< surface height [m]
};

// Union of the half-space z <= height and a ball whose cap above the plane has base radius r
// and height H: R = (r^2 + H^2) / (2 H), centre at z = height + H - R. min() of the two exact
// SDFs is exact outside the union and, inside, a lower bound on the distance to its boundary
// (the distance to the complement of a union is at least that to each member's complement).
class DomeTerrain final : public Terrain {
 public:
  DomeTerrain(double height, const Vec2& c, double r, double H)
      : h_(height), apex_(height + H), R_((r * r + H * H) / (2.0 * H)), centre_(c.x(), c.y(), height + H - R_) {}
  // The sphere's |p - c| - R as (|p - c|^2 - R^2) / (|p - c| + R), with |p - c|^2 - R^2 =
  // rho^2 + e (e + 2R), e = z - apex: no difference of two numbers of size R. A flat cap (base
  // radius 1e6 m, height 1e-6 m: R = 5e17 m, whose ulp is 64 m) lost its terrain in the plain
  // form (13.0 m^3 of soil against the plane's 10.1 in docs/hostile_input.md's case).
  double sdf(const Vec3& p) const override {
    const double dx = p.x() - centre_.x(), dy = p.y() - centre_.y(), e = p.z() - apex_;
    const double rho2 = dx * dx + dy * dy;
    const double dist = std::sqrt(rho2 + (e + R_) * (e + R_));
    return std::min(p.z() - h_, (rho2 + e * (e + 2.0 * R_)) / (dist + R_));
  }

 private:
  double h_;     ///< plane height [m]
  double apex_;  ///< height of the cap's top [m]
  double R_;     ///< sphere radius [m]
  Vec3 centre_;  ///< sphere centre [m]
};

// Heightfield SDF as a Lipschitz lower bound. For a height function h with |grad h| <= L on
// the xy-disc of radius r = |z - h(x, y)| around (x, y) (the closest surface point lies in
// it, because (x, y, h(x, y)) is at distance r), the distance d to the graph obeys
// r <= |dz| + L |dxy| <= sqrt(1 + L^2) d, so f = (z - h) / sqrt(1 + L^2) has the exact sign
// and |f| <= d. Where the surface is planar within reach this is the first-order estimate
// (z - h) / sqrt(1 + |grad h|^2), exact for a plane; on curved relief it under-estimates
// |d| by O(r^2 * curvature), which the band clamp [-dx, dx] keeps small.
inline double heightfieldSdf(double e, double slope_bound) {
  return e / std::sqrt(1.0 + slope_bound * slope_bound);
}

class SineTerrain final : public Terrain {
 public:
  SineTerrain(double height, std::vector<SineWave> waves) : h_(height), waves_(std::move(waves)) {
    for (const SineWave& w : waves_) {
      if (!std::isfinite(w.amplitude) || !w.wavevector.allFinite() || !std::isfinite(w.phase))
        throw Error("sine terrain: non-finite wave parameter");
      const double k = w.wavevector.norm();
      slope_max_ += std::abs(w.amplitude) * k;       // |grad h| <= sum |a| |k|
      hessian_max_ += std::abs(w.amplitude) * k * k;  // ||Hess h||_2 <= sum |a| |k|^2
    }
  }
  double sdf(const Vec3& p) const override {
    double h, gn;
    heightAndSlope(p.x(), p.y(), h, gn);
    return fromHeight(p.z() - h, gn);
  }
  void sdfColumn(double x, double y, const double* z, int n, double* out) const override {
    double h, gn;
    heightAndSlope(x, y, h, gn);
    for (int k = 0; k < n; ++k) out[k] = fromHeight(z[k] - h, gn);
  }

 private:
  void heightAndSlope(double x, double y, double& h, double& gn) const {
    h = h_;
    Vec2 g = Vec2::Zero();
    for (const SineWave& w : waves_) {
      const double arg = w.wavevector.dot(Vec2(x, y)) + w.phase;
      h += w.amplitude * std::cos(arg);
      g -= w.amplitude * std::sin(arg) * w.wavevector;
    }
    gn = g.norm();
  }
  // e = z - h(x, y) [m], gn = |grad h(x, y)| [-].
  double fromHeight(double e, double gn) const {
    const double r = std::abs(e);
    // Two rigorous lower bounds; the larger is kept.
    // (1) Lipschitz bound with the slope anywhere within reach r = |e|:
    //     |grad h(q)| <= |grad h(p)| + M r, M the Hessian norm bound.
    const double L = std::min(slope_max_, gn + hessian_max_ * r);
    const double d1 = r / std::sqrt(1.0 + L * L);
    // (2) Taylor bound: with s = |q_xy - p_xy| <= d, |h(q) - h(p)| <= |g| s + M s^2 / 2, so
    //     r <= sqrt(1 + |g|^2) d + M d^2 / 2; d is at least the positive root.
    const double A = std::sqrt(1.0 + gn * gn);
    const double d2 = 2.0 * r / (A + std::sqrt(A * A + 2.0 * hessian_max_ * r));
    return std::copysign(std::max(d1, d2), e);
  }

  double h_;  ///< mean height [m]
  std::vector<SineWave> waves_;
  double slope_max_ = 0.0;    ///< global bound on |grad h| [-]
  double hessian_max_ = 0.0;  ///< global bound on the Hessian norm [1/m]
};

// ---- heightmap images ----------------------------------------------------------------

constexpr double kMaxHeightmapPixels = 4.0e8;   ///< the loader refuses larger images

struct GreyImage {
  int width = 0, height = 0;
  std::vector<double> value;  ///< grey level / max level in [0, 1], row 0 = top of the image
};

// Netpbm grey map: P2 (ASCII) or P5 (binary, 1 or 2 bytes big-endian per sample).
GreyImage readPgm(const std::string& path, const std::string& bytes) {
  size_t pos = 2;
  auto next_int = [&](const char* what) -> long {
    for (;;) {  // skip blanks and '#' comments
      while (pos < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
      if (pos < bytes.size() && bytes[pos] == '#') {
        while (pos < bytes.size() && bytes[pos] != '\n') ++pos;
        continue;
      }
      break;
    }
    long v = 0;
    size_t start = pos;
    while (pos < bytes.size() && std::isdigit(static_cast<unsigned char>(bytes[pos]))) {
      v = v * 10 + (bytes[pos] - '0');
      if (v > 1000000000L) throw Error(path + ": PGM " + what + " too large");
      ++pos;
    }
    if (pos == start) throw Error(path + ": PGM: bad or missing " + std::string(what));
    return v;
  };
  const bool ascii = bytes[1] == '2';
  GreyImage img;
  img.width = int(next_int("width"));
  img.height = int(next_int("height"));
  const long maxval = next_int("maxval");
  if (maxval < 1 || maxval > 65535) throw Error(path + ": PGM maxval must be in [1, 65535]");
  if (img.width < 1 || img.height < 1 || double(img.width) * img.height > kMaxHeightmapPixels)
    throw Error(path + ": PGM size out of range");
  const size_t n = size_t(img.width) * img.height;
  // Check the claimed size against the bytes present before allocating: a 20000 x 20000
  // header with no data must not allocate 3.2 GB first. An ASCII sample takes at least two
  // bytes (a digit and a separator), a binary one 1 or 2.
  const size_t rest = bytes.size() > pos ? bytes.size() - pos : 0;
  const size_t need = ascii ? 2 * n - 1 : 1 + n * (maxval > 255 ? 2 : 1);
  if (rest < need) {
    throw Error(path + ": PGM data truncated: the header claims " + std::to_string(img.width) + " x " +
                std::to_string(img.height) + " samples, which need at least " + std::to_string(need) +
                " bytes; the file has " + std::to_string(rest) + " after the header");
  }
  img.value.resize(n);
  if (ascii) {
    for (size_t i = 0; i < n; ++i) {
      const long v = next_int("sample");
      if (v > maxval) throw Error(path + ": PGM sample above maxval");
      img.value[i] = double(v) / double(maxval);
    }
    return img;
  }
  ++pos;  // exactly one whitespace byte separates the header from binary data
  const int bps = maxval > 255 ? 2 : 1;
  if (bytes.size() < pos + n * bps) throw Error(path + ": PGM data truncated");
  const auto* d = reinterpret_cast<const unsigned char*>(bytes.data() + pos);
  for (size_t i = 0; i < n; ++i) {
    const long v = bps == 1 ? d[i] : (long(d[2 * i]) << 8) | d[2 * i + 1];
    if (v > maxval) throw Error(path + ": PGM sample above maxval");
    img.value[i] = double(v) / double(maxval);
  }
  return img;
}

GreyImage readGreyImage(const std::string& path) {
  errno = 0;
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    const int err = errno;  // the OS's reason ("Permission denied"), as the scene loader gives it
    throw Error(path + ": cannot open heightmap image" + (err ? std::string(": ") + std::strerror(err) : std::string()));
  }
  f.seekg(0, std::ios::end);
  const std::streamoff file_bytes = f.tellg();
  f.seekg(0, std::ios::beg);
  if (file_bytes > (std::streamoff(1) << 30)) throw Error(path + ": heightmap image larger than 1 GiB");
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() >= 2 && bytes[0] == 'P' && (bytes[1] == '2' || bytes[1] == '5'))
    return readPgm(path, bytes);
  // PNG through stb_image, converted to one grey channel; 16-bit PNGs keep their precision.
  // Only PNG: fuzzing found that the system stb_image overflows its buffer on a 16-bit PPM
  // (P6, maxval 510; fuzz/regressions/pgm_loader/), and no other format is needed.
  if (!hasPngSignature(bytes))
    throw Error(path + ": unsupported heightmap image format (PGM P2/P5 or PNG)");
  if (const std::string bad = pngCorruptChunk(bytes); !bad.empty()) throw Error(path + ": " + bad);
  if (const std::string cut = pngTruncation(bytes); !cut.empty()) throw Error(path + ": " + cut);
  GreyImage img;
  int w = 0, h = 0, channels = 0;
  const auto* buf = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int len = int(bytes.size());
  // The decoder allocates what the header claims: bound it by the file's length (zlib
  // compresses at most ~1032:1) and by the PGM limit before decoding.
  if (stbi_info_from_memory(buf, len, &w, &h, &channels) &&
      (double(w) * h > kMaxHeightmapPixels || double(w) * h > kMaxPngPixelsPerByte * double(bytes.size()))) {
    throw Error(path + ": image header claims " + std::to_string(w) + " x " + std::to_string(h) +
                " pixels, more than the file's " + std::to_string(bytes.size()) + " bytes can hold");
  }
  if (stbi_is_16_bit_from_memory(buf, len)) {
    stbi_us* px = stbi_load_16_from_memory(buf, len, &w, &h, &channels, 1);
    if (!px) throw Error(path + ": cannot decode image: " + stbi_failure_reason());
    img.value.resize(size_t(w) * h);
    for (size_t i = 0; i < img.value.size(); ++i) img.value[i] = px[i] / 65535.0;
    stbi_image_free(px);
  } else {
    stbi_uc* px = stbi_load_from_memory(buf, len, &w, &h, &channels, 1);
    if (!px) throw Error(path + ": cannot decode image: " + stbi_failure_reason());
    img.value.resize(size_t(w) * h);
    for (size_t i = 0; i < img.value.size(); ++i) img.value[i] = px[i] / 255.0;
    stbi_image_free(px);
  }
  img.width = w;
  img.height = h;
  return img;
}

// Samples sit on a regular lattice: column c at x = c * sx / (W - 1), image row r at
// y = sy - r * sy / (H - 1) (the image is a map seen from above, north = +y up). Bilinear
// between samples; outside [0, sx] x [0, sy] the height is clamped to the edge.
class HeightmapTerrain final : public Terrain {
 public:
  HeightmapTerrain(const std::string& path, const Vec2& size, double z0, double z1) {
    if (!(size.x() > 0.0) || !(size.y() > 0.0) || !size.allFinite())
      throw Error(path + ": heightmap size must be positive");
    if (!std::isfinite(z0) || !std::isfinite(z1)) throw Error(path + ": height range not finite");
    const GreyImage img = readGreyImage(path);
    if (img.width < 2 || img.height < 2) throw Error(path + ": heightmap needs at least 2x2 pixels");
    nx_ = img.width;
    ny_ = img.height;
    hx_ = size.x() / (nx_ - 1);
    hy_ = size.y() / (ny_ - 1);
    h_.resize(size_t(nx_) * ny_);
    for (int j = 0; j < ny_; ++j)  // store bottom row (y = 0) first
      for (int i = 0; i < nx_; ++i)
        h_[size_t(j) * nx_ + i] = z0 + (z1 - z0) * img.value[size_t(ny_ - 1 - j) * nx_ + i];
    // Largest slope per cell: |grad h|^2 of a bilinear patch is convex, so its maximum is
    // at a corner, where the gradient takes one of the two edge differences per axis.
    cell_gx2_.resize(size_t(nx_ - 1) * (ny_ - 1));
    cell_gy2_.resize(cell_gx2_.size());
    for (int j = 0; j + 1 < ny_; ++j)
      for (int i = 0; i + 1 < nx_; ++i) {
        const double h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
        const double gx0 = (h10 - h00) / hx_, gx1 = (h11 - h01) / hx_;
        const double gy0 = (h01 - h00) / hy_, gy1 = (h11 - h10) / hy_;
        const size_t c = size_t(j) * (nx_ - 1) + i;
        cell_gx2_[c] = std::max(gx0 * gx0, gx1 * gx1);
        cell_gy2_[c] = std::max(gy0 * gy0, gy1 * gy1);
        slope2_max_ = std::max(slope2_max_, cell_gx2_[c] + cell_gy2_[c]);
      }
    buildPyramid();
  }

  double height(double x, double y) const {
    const double u = std::clamp(x / hx_, 0.0, double(nx_ - 1));
    const double v = std::clamp(y / hy_, 0.0, double(ny_ - 1));
    const int i = std::min(int(u), nx_ - 2), j = std::min(int(v), ny_ - 2);
    const double s = u - i, t = v - j;
    return (1 - t) * ((1 - s) * at(i, j) + s * at(i + 1, j)) + t * ((1 - s) * at(i, j + 1) + s * at(i + 1, j + 1));
  }

  double sdf(const Vec3& p) const override {
    const double e = p.z() - height(p.x(), p.y());
    return fromHeight(p, e, std::abs(e));
  }
  void sdfColumn(double x, double y, const double* z, int n, double* out) const override {
    const double h = height(x, y);
    for (int k = 0; k < n; ++k) out[k] = fromHeight(Vec3(x, y, z[k]), z[k] - h, std::abs(z[k] - h));
  }
  // The slope bound over a square of half-width rho = min(|e|, band): the closest surface
  // point q is either at least rho away, or within the square, where |e| <= sqrt(1 + L^2) d
  // (the bound above). So d >= min(rho, |e| / sqrt(1 + L_rho^2)), and with rho = band the
  // clamped value is exact wherever the heightmap is planar within the band's reach, however
  // steep it is farther away. Where |e| <= band, rho = |e|: sdf()'s value.
  void sdfColumnBand(double x, double y, const double* z, int n, double band, double* out) const override {
    const double h = height(x, y);
    for (int k = 0; k < n; ++k) {
      const double e = z[k] - h;
      const double rho = std::min(std::abs(e), band);
      out[k] = std::clamp(fromHeight(Vec3(x, y, z[k]), e, rho), -rho, rho);
    }
  }

 private:
  // p: query point [m]; e = z - h(x, y) [m]; r: half-width of the square whose slopes bound
  // the surface near p [m] (|e|: the full lower bound of heightfieldSdf).
  double fromHeight(const Vec3& p, double e, double r) const {
    // Cells touched by the square [x - r, x + r] x [y - r, y + r], clamped to the image (the
    // clamped extension outside has slopes bounded by the edge cells').
    // Clamped as doubles before the conversion (pixels of 1e-12 m put a point a metre away
    // 10^12 pixels out, beyond int).
    auto cell = [](double u, int n) { return int(std::clamp(std::floor(u), 0.0, double(n - 2))); };
    const int i0 = cell((p.x() - r) / hx_, nx_), i1 = cell((p.x() + r) / hx_, nx_);
    const int j0 = cell((p.y() - r) / hy_, ny_), j1 = cell((p.y() + r) / hy_, ny_);
    // Beyond the image edge the clamped height does not vary across the edge: when the
    // square lies wholly beyond an edge in x (or y), that gradient component is zero there.
    const double wx = (p.x() + r < 0.0 || p.x() - r > hx_ * (nx_ - 1)) ? 0.0 : 1.0;
    const double wy = (p.y() + r < 0.0 || p.y() - r > hy_ * (ny_ - 1)) ? 0.0 : 1.0;
    double L2 = 0.0;
    if (double(i1 - i0 + 1) * (j1 - j0 + 1) <= 64.0) {
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const size_t c = size_t(j) * (nx_ - 1) + i;
          L2 = std::max(L2, wx * cell_gx2_[c] + wy * cell_gy2_[c]);
        }
    } else {
      L2 = pyramidSlope2(i0, i1, j0, j1, wx, wy);
    }
    return heightfieldSdf(e, std::sqrt(L2));
  }

  // Max (dh/dx)^2 and (dh/dy)^2 over blocks of 2^m x 2^m cells, level m = 1, 2, ... (level 0
  // is cell_gx2_, cell_gy2_): a square of more than 64 cells reads at most 2 x 2 blocks of
  // the first level whose blocks are as wide as it, a bound over at most 4x its area, local
  // (before, it took the image's steepest slope: one cliff anywhere shrank every value).
  struct Level {
    int nx = 0, ny = 0;
    std::vector<double> gx2, gy2;
  };
  void buildPyramid() {
    int nx = nx_ - 1, ny = ny_ - 1;
    const std::vector<double>* gx = &cell_gx2_;
    const std::vector<double>* gy = &cell_gy2_;
    while (nx > 1 || ny > 1) {
      Level l;
      l.nx = (nx + 1) / 2;
      l.ny = (ny + 1) / 2;
      l.gx2.assign(size_t(l.nx) * l.ny, 0.0);
      l.gy2.assign(l.gx2.size(), 0.0);
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          const size_t c = size_t(j) * nx + i, b = size_t(j / 2) * l.nx + i / 2;
          l.gx2[b] = std::max(l.gx2[b], (*gx)[c]);
          l.gy2[b] = std::max(l.gy2[b], (*gy)[c]);
        }
      levels_.push_back(std::move(l));
      gx = &levels_.back().gx2;
      gy = &levels_.back().gy2;
      nx = levels_.back().nx;
      ny = levels_.back().ny;
    }
  }
  double pyramidSlope2(int i0, int i1, int j0, int j1, double wx, double wy) const {
    const int side = std::max(i1 - i0, j1 - j0) + 1;
    int m = 1;
    while ((1 << m) < side) ++m;
    if (m > int(levels_.size())) return slope2_max_;
    const Level& l = levels_[size_t(m - 1)];
    double gx2 = 0.0, gy2 = 0.0;
    for (int bj = j0 >> m; bj <= (j1 >> m); ++bj)
      for (int bi = i0 >> m; bi <= (i1 >> m); ++bi) {
        const size_t b = size_t(bj) * l.nx + bi;
        gx2 = std::max(gx2, l.gx2[b]);
        gy2 = std::max(gy2, l.gy2[b]);
      }
    return wx * gx2 + wy * gy2;
  }

  double at(int i, int j) const { return h_[size_t(j) * nx_ + i]; }
  int nx_ = 0, ny_ = 0;
  double hx_ = 1.0, hy_ = 1.0;     ///< sample spacing [m]
  std::vector<double> h_;          ///< heights [m], row j at y = j * hy
  std::vector<double> cell_gx2_;   ///< per cell: max (dh/dx)^2 over the cell [-]
  std::vector<double> cell_gy2_;   ///< per cell: max (dh/dy)^2 over the cell [-]
  double slope2_max_ = 0.0;        ///< max |grad h|^2 over the image [-]
  std::vector<Level> levels_;      ///< slope maxima over 2^m x 2^m cells, m = 1, 2, ... (buildPyramid)
};

class MeshTerrain final : public Terrain {
 public:
  MeshTerrain(ObjMesh m, const std::string& name, const Aabb* grid)
      : sdf_(std::move(m.vertices), std::move(m.triangles)) {
    checkTerrainMesh(analyseMesh(sdf_.vertices(), sdf_.triangles()), name, grid);
  }
  double sdf(const Vec3& p) const override { return sdf_.signedDistance(p); }

 private:
  MeshSdf sdf_;
};

}  // namespace

std::unique_ptr<Terrain> makePlaneTerrain(double height) {
  if (!std::isfinite(height)) throw Error("plane terrain: height must be finite");
  return std::make_unique<PlaneTerrain>(height);
}

std::unique_ptr<Terrain> makeDomeTerrain(double height, const Vec2& center, double radius,
                                         double dome_height) {
  if (!std::isfinite(height) || !center.allFinite()) throw Error("dome terrain: non-finite height or center");
  if (!(radius > 0.0) || !std::isfinite(radius)) throw Error("dome terrain: radius must be positive");
  if (!(dome_height > 0.0) || !std::isfinite(dome_height))
    throw Error("dome terrain: dome_height must be positive");
  return std::make_unique<DomeTerrain>(height, center, radius, dome_height);
}

double heightmapHeaderPixels(const std::string& path) {
  // A PNG's size is in its first chunk (IHDR, bytes 16-23); a PGM's header is read byte by
  // byte up to its height, however long its comments. A claim the loader refuses before it
  // allocates (more pixels than the file can hold, or than it takes at all) is 0 here, so
  // that the loader's own message names what is wrong with the file.
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) return 0.0;
  const double file_bytes = double(f.tellg());
  f.seekg(0);
  auto claim = [&](double pixels, double per_byte) {
    return pixels <= kMaxHeightmapPixels && pixels <= per_byte * file_bytes ? pixels : 0.0;
  };
  char magic[2] = {0, 0};
  f.read(magic, 2);
  if (f.gcount() == 2 && magic[0] == 'P' && (magic[1] == '2' || magic[1] == '5')) {
    double n[2] = {0.0, 0.0};  // width, height
    int ch = f.get();
    for (double& x : n) {
      for (;;) {  // blanks and '#' comments, as readPgm skips them
        while (ch != EOF && std::isspace(ch)) ch = f.get();
        if (ch != '#') break;
        while (ch != EOF && ch != '\n') ch = f.get();
      }
      int digits = 0;  // leading zeros included, as readPgm reads them
      for (; ch != EOF && std::isdigit(ch); ++digits, ch = f.get()) {
        x = 10.0 * x + double(ch - '0');
        if (x > 1e9) return 0.0;  // readPgm: "too large"
      }
      if (digits == 0) return 0.0;
    }
    return claim(n[0] * n[1], 1.0);  // a sample takes at least a byte, binary or ASCII
  }
  std::string head(64, '\0');
  f.seekg(0);
  f.read(head.data(), std::streamsize(head.size()));
  head.resize(size_t(f.gcount()));
  // Only PNG goes to stb (as in readGreyImage): its other decoders are not trusted.
  if (!hasPngSignature(head)) return 0.0;
  int w = 0, h = 0, channels = 0;
  if (!stbi_info_from_memory(reinterpret_cast<const stbi_uc*>(head.data()), int(head.size()), &w, &h, &channels))
    return 0.0;
  return claim(double(w) * double(h), kMaxPngPixelsPerByte);
}

std::unique_ptr<Terrain> makeHeightmapTerrain(const std::string& path, const Vec2& size,
                                              double z0, double z1) {
  return std::make_unique<HeightmapTerrain>(path, size, z0, z1);
}

std::unique_ptr<Terrain> makeMeshTerrain(const std::string& obj_path, const Aabb* grid) {
  return std::make_unique<MeshTerrain>(loadObj(obj_path), obj_path, grid);
}

std::unique_ptr<Terrain> makeSineTerrain(double height, std::vector<SineWave> waves) {
  if (!std::isfinite(height)) throw Error("sine terrain: height must be finite");
  return std::make_unique<SineTerrain>(height, std::move(waves));
}

// ---- grid fill -------------------------------------------------------------------------

namespace {

enum : uint8_t { kAirBlock = 0, kSoilBlock = 1, kNearBlock = 2 };

// Runs body(i) for i in [0, n) on `threads` threads, interleaved (i % threads). Each i must
// write only its own outputs: then the result does not depend on the thread count.
template <class F>
void parallelFor(long n, int threads, const F& body) {
  if (threads <= 1 || n < 2) {
    for (long i = 0; i < n; ++i) body(i);
    return;
  }
  std::vector<std::exception_ptr> errors(threads);
  auto run = [&](int t) {
    try {
      for (long i = t; i < n; i += threads) body(i);
    } catch (...) {
      errors[t] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
  run(0);
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// Shared state of one fillGrid() call, split by phase (the comment above fillGrid()).
struct GridFill {
  static constexpr int B = SparseGrid::kBlock;
  static constexpr int S = 4;  // blocks per superblock edge

  GridFill(SparseGrid& g, const Terrain& t, int n) : grid(g), terrain(t), threads(n) {}

  SparseGrid& grid;
  const Terrain& terrain;
  int threads;
  double dx = grid.dx();                 ///< grid spacing [m]
  Vec3i dims = grid.dims();
  Vec3i bd = grid.blockDims();
  Vec3 origin = grid.origin();           ///< [m]
  double sqrt3 = std::sqrt(3.0);
  // Relative margin against round-off in the SDF evaluation (keeps the test conservative).
  double margin = dx * (1.0 + 1e-6);     ///< [m]
  float fdx = float(dx);                 ///< clamp bound [m]
  std::vector<uint8_t> state;            ///< per block, x fastest

  size_t blockIndex(int bi, int bj, int bk) const { return (size_t(bk) * bd.y() + bj) * bd.x() + bi; }

  // Classifies the cube of n^3 vertices starting at vertex v0: Air/Soil when provably
  // uniform, Near otherwise.
  uint8_t classify(const Vec3i& v0, int n) const {
    const double half = 0.5 * (n - 1);
    const Vec3 c = origin + dx * (v0.cast<double>() + Vec3::Constant(half));
    const double f = terrain.sdf(c);
    if (std::abs(f) > sqrt3 * half * dx + margin) return f > 0 ? kAirBlock : kSoilBlock;
    return kNearBlock;
  }

  // Clamped values of one vertex column (x, y fixed) of block b, in-grid vertices only.
  void column(const Vec3i& v0, int i, int j, int nk, float* out) const {
    double z[B], f[B];
    for (int k = 0; k < nk; ++k) z[k] = grid.position(v0.x() + i, v0.y() + j, v0.z() + k).z();
    const Vec3 p = grid.position(v0.x() + i, v0.y() + j, v0.z());
    terrain.sdfColumnBand(p.x(), p.y(), z, nk, dx, f);
    for (int k = 0; k < nk; ++k) out[k] = std::clamp(float(f[k]), -fdx, fdx);
  }

  Vec3i extent(const Vec3i& v0) const {
    return Vec3i(std::min(B, dims.x() - v0.x()), std::min(B, dims.y() - v0.y()), std::min(B, dims.z() - v0.z()));
  }

  // Block state from the distance bounds, coarse to fine: superblock, block, octants.
  uint8_t classifyBlock(int bi, int bj, int bk, uint8_t coarse) const {
    uint8_t st = coarse;
    if (st == kNearBlock) st = classify(Vec3i(bi, bj, bk) * B, B);
    if (st != kNearBlock) return st;
    // Octants: uniform when all octants inside the grid are uniform alike.
    int air = 0, soil = 0, count = 0;
    for (int o = 0; o < 8; ++o) {
      const Vec3i v0 = Vec3i(bi, bj, bk) * B + Vec3i(o & 1, (o >> 1) & 1, o >> 2) * (B / 2);
      if (v0.x() >= dims.x() || v0.y() >= dims.y() || v0.z() >= dims.z()) continue;
      ++count;
      const uint8_t os = classify(v0, B / 2);
      if (os == kNearBlock) break;
      (os == kAirBlock ? air : soil)++;
    }
    if (air == count) return kAirBlock;
    if (soil == count) return kSoilBlock;
    return st;
  }

  void classifyByBounds() {
    state.assign(size_t(long(bd.x()) * bd.y() * bd.z()), kNearBlock);
    const Vec3i sd((bd.x() + S - 1) / S, (bd.y() + S - 1) / S, (bd.z() + S - 1) / S);
    const long nsuper = long(sd.x()) * sd.y() * sd.z();
    parallelFor(nsuper, threads, [&](long s) {
      const Vec3i sb(int(s % sd.x()), int((s / sd.x()) % sd.y()), int(s / (long(sd.x()) * sd.y())));
      const uint8_t coarse = classify(sb * (S * B), S * B);
      for (int bk = sb.z() * S; bk < std::min(bd.z(), (sb.z() + 1) * S); ++bk)
        for (int bj = sb.y() * S; bj < std::min(bd.y(), (sb.y() + 1) * S); ++bj)
          for (int bi = sb.x() * S; bi < std::min(bd.x(), (sb.x() + 1) * S); ++bi)
            state[blockIndex(bi, bj, bk)] = classifyBlock(bi, bj, bk, coarse);
    });
  }

  // Exact test for the blocks the bounds could not settle, so that dense storage is
  // reserved once and exactly: a block is uniform iff all its in-grid clamped values equal
  // the same +-dx. Columns are visited in a scattered fixed order (23 is coprime with 64)
  // and the scan stops at the first differing value, which a block crossed by the surface
  // shows within a column or two.
  void classifyExactly() {
    std::vector<Vec3i> near;
    for (int bk = 0; bk < bd.z(); ++bk)
      for (int bj = 0; bj < bd.y(); ++bj)
        for (int bi = 0; bi < bd.x(); ++bi)
          if (state[blockIndex(bi, bj, bk)] == kNearBlock) near.emplace_back(bi, bj, bk);
    parallelFor(long(near.size()), threads, [&](long n) {
      const Vec3i b = near[size_t(n)];
      const Vec3i v0 = b * B, e = extent(v0);
      float first = 0.0f, col[B];
      bool have = false, uniform = true;
      for (int c = 0; c < B * B && uniform; ++c) {
        const int q = (c * 23) % (B * B), i = q % B, j = q / B;
        if (i >= e.x() || j >= e.y()) continue;
        column(v0, i, j, e.z(), col);
        if (!have) {
          first = col[0];
          have = true;
          if (first != fdx && first != -fdx) uniform = false;
        }
        for (int k = 0; k < e.z() && uniform; ++k) uniform = col[k] == first;
      }
      state[blockIndex(b.x(), b.y(), b.z())] =
          uniform ? (first > 0 ? kAirBlock : kSoilBlock) : kNearBlock;
    });
  }

  // Serial: uniform blocks first (frees their slots), then allocate the dense ones at once.
  // Returns the dense blocks.
  std::vector<Vec3i> allocate() {
    std::vector<Vec3i> dense;
    for (int bk = 0; bk < bd.z(); ++bk)
      for (int bj = 0; bj < bd.y(); ++bj)
        for (int bi = 0; bi < bd.x(); ++bi) {
          const uint8_t st = state[blockIndex(bi, bj, bk)];
          if (st == kAirBlock) grid.setBlockUniform(bi, bj, bk, SparseGrid::BlockState::Air);
          else if (st == kSoilBlock) grid.setBlockUniform(bi, bj, bk, SparseGrid::BlockState::Soil);
          else dense.emplace_back(bi, bj, bk);
        }
    state = std::vector<uint8_t>();
    size_t fresh = 0;
    for (const Vec3i& b : dense)
      if (grid.blockState(b.x(), b.y(), b.z()) != SparseGrid::BlockState::Dense) ++fresh;
    grid.reserveDenseBlocks(grid.denseBlockCount() + fresh);
    for (const Vec3i& b : dense) grid.denseBlock(b.x(), b.y(), b.z());
    return dense;
  }

  void fillDense(const std::vector<Vec3i>& dense) {
    std::vector<float*> data(dense.size());  // stable now: no further allocation
    for (size_t i = 0; i < dense.size(); ++i) data[i] = grid.denseBlock(dense[i].x(), dense[i].y(), dense[i].z());
    parallelFor(long(dense.size()), threads, [&](long n) {
      const Vec3i v0 = dense[size_t(n)] * B, e = extent(v0);
      float* d = data[size_t(n)];
      float col[B];
      for (int j = 0; j < e.y(); ++j)
        for (int i = 0; i < e.x(); ++i) {
          column(v0, i, j, e.z(), col);
          for (int k = 0; k < e.z(); ++k) d[(k * B + j) * B + i] = col[k];
        }
      // Vertices beyond the grid (partial blocks on the far faces) copy their nearest in-grid
      // vertex: a smooth extension for consumers of blockData(); get() reads them as air.
      if (e != Vec3i::Constant(B)) {
        for (int k = 0; k < B; ++k)
          for (int j = 0; j < B; ++j)
            for (int i = 0; i < B; ++i)
              if (i >= e.x() || j >= e.y() || k >= e.z())
                d[(k * B + j) * B + i] = d[(std::min(k, e.z() - 1) * B + std::min(j, e.y() - 1)) * B + std::min(i, e.x() - 1)];
      }
    });
    for (const Vec3i& b : dense) grid.touchBlock(b.x(), b.y(), b.z());
  }
};

}  // namespace

// Block classification (docs/model.md section 1: values clamped to [-dx, dx]). The terrain SDF f is a
// lower bound on |distance| with the exact sign, and the distance is 1-Lipschitz, so if
// |f(c)| > rho + dx at the centre c of a region whose vertices lie within rho of c, every
// vertex there has |distance| > dx and its clamped value is exactly the sign times dx: the
// region is uniform. The test runs coarse to fine: superblocks of 4^3 blocks, blocks, then
// the 8 octants (4^3 vertices) of a block. Blocks that pass none get an exact test (below)
// before any storage is allocated, so the grid holds exactly the blocks with a value
// strictly inside the band and its dense storage is reserved once, without slack.
void fillGrid(SparseGrid& grid, const Terrain& terrain, int threads) {
  if (threads < 1) throw Error("fillGrid: thread count must be >= 1");
  GridFill fill(grid, terrain, threads);
  fill.classifyByBounds();
  fill.classifyExactly();
  fill.fillDense(fill.allocate());
}

void fillGrid(SparseGrid& grid, const Terrain& terrain) { fillGrid(grid, terrain, 2); }

}  // namespace terracut
