// RGB8 raster image and its PNG input/output (stb_image / stb_image_write).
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

  Image() = default;
  /// A width x height image filled with one colour.
  Image(int w, int h, uint8_t r = 0, uint8_t g = 0, uint8_t b = 0);

  bool empty() const { return width <= 0 || height <= 0; }
  uint8_t* pixel(int x, int y) { return rgb.data() + 3 * (static_cast<size_t>(y) * width + x); }
  const uint8_t* pixel(int x, int y) const {
    return rgb.data() + 3 * (static_cast<size_t>(y) * width + x);
  }
  bool operator==(const Image& o) const {
    return width == o.width && height == o.height && rgb == o.rgb;
  }
};

/// Most pixels readPng decodes: 4x the largest frame (render.width, render.height <= 4096),
/// 64 MB as RGB.
inline constexpr double kMaxImagePixels = 4.0 * 4096.0 * 4096.0;

/// Read a PNG (grey, grey+alpha, RGB or RGBA; alpha is dropped). Throws Error naming the
/// path and the reason when the file is missing or unreadable (the OS's reason), a folder or
/// not a regular file (a device, pipe or socket), larger than 1 GiB, not a PNG (other formats
/// are refused: the system stb_image's are not all safe), claims more than kMaxImagePixels
/// or more pixels than 1100 per file byte (zlib's ratio), or cannot be decoded.
Image readPng(const std::string& path);

/// Write an image as an 8-bit RGB PNG. Atomic: the data goes to a temporary file in the
/// same directory which is then renamed over `path`, so a crash or a full disk never
/// leaves a half-written frame behind. Throws Error for an empty image, OutputError
/// (core/error.h: a runtime failure, with the OS's reason) when the file cannot be written;
/// the temporary is removed.
void writePng(const std::string& path, const Image& image);

}  // namespace terracut
