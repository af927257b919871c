// RGB8 raster image, with an optional alpha channel, and its PNG input/output (stb_image /
// stb_image_write).
//
// Rows are stored top to bottom (the PNG order); the renderer flips OpenGL's bottom-up
// buffer when it reads it back, so nothing downstream has to think about orientation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace terracut {

struct Image {
  int width = 0;             ///< [px]
  int height = 0;            ///< [px]
  std::vector<uint8_t> rgb;  ///< 3 bytes (R, G, B) per pixel, rows top to bottom
  /// Opacity per pixel (0 transparent .. 255 opaque), rows top to bottom; empty: every pixel
  /// opaque (the renderer's frames, and a PNG without alpha or whose alpha is 255 throughout).
  std::vector<uint8_t> alpha;

  Image() = default;
  /// A width x height image filled with one colour.
  Image(int w, int h, uint8_t r = 0, uint8_t g = 0, uint8_t b = 0);

  bool empty() const { return width <= 0 || height <= 0; }
  uint8_t* pixel(int x, int y) { return rgb.data() + 3 * (static_cast<size_t>(y) * width + x); }
  const uint8_t* pixel(int x, int y) const {
    return rgb.data() + 3 * (static_cast<size_t>(y) * width + x);
  }
  /// The opacity of pixel i (y * width + x): 255 without an alpha channel.
  uint8_t opacity(size_t i) const { return alpha.empty() ? uint8_t(255) : alpha[i]; }
  bool operator==(const Image& o) const {
    if (width != o.width || height != o.height || rgb != o.rgb) return false;
    if (alpha.empty() && o.alpha.empty()) return true;
    for (size_t i = 0, n = static_cast<size_t>(width) * height; i < n; ++i)
      if (opacity(i) != o.opacity(i)) return false;
    return true;
  }
};

/// Most pixels readPng decodes: 4x the largest frame (render.width, render.height <= 4096),
/// 64 MB as RGB.
inline constexpr double kMaxImagePixels = 4.0 * 4096.0 * 4096.0;

/// Read a PNG (grey, grey+alpha, RGB or RGBA) as RGB, and its alpha into Image::alpha when the
/// file has an alpha channel that is not 255 throughout (until 2026-12-25 alpha was dropped,
/// so an opaque image and the same colours fully transparent compared equal). Throws Error naming the
/// path and the reason when the file is missing or unreadable (the OS's reason), a folder or
/// not a regular file (a device, pipe or socket), larger than 1 GiB, not a PNG (other formats
/// are refused: the system stb_image's are not all safe), claims more than kMaxImagePixels
/// or more pixels than 1100 per file byte (zlib's ratio), or cannot be decoded.
Image readPng(const std::string& path);

/// Write an image as an 8-bit RGB PNG, or RGBA when it has an alpha channel. Atomic: the data goes to a temporary file in the
/// same directory which is then renamed over `path`, so a crash or a full disk never
/// leaves a half-written frame behind. Throws Error for an empty image, OutputError
/// (core/error.h: a runtime failure, with the OS's reason) when the file cannot be written;
/// the temporary is removed.
void writePng(const std::string& path, const Image& image);

}  // namespace terracut
