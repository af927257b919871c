// What the project's PNG readers check before the system stb_image decodes a file: the
// heightmap loader and its memory estimate (levelset/terrain.cpp) and readPng (render/image.cpp,
// behind `terracut compare` and the render reference checks). docs/hostile_input.md, "Limits".
#pragma once

#include <string>

namespace terracut {

/// The most pixels a PNG of a given size can hold, per file byte: zlib compresses at most
/// about 1032:1, so a header claiming more is a corrupt or hostile file, refused before the
/// decoder allocates what it claims.
inline constexpr double kMaxPngPixelsPerByte = 1100.0;

/// Whether `bytes` starts with the PNG signature. Only PNGs go to stb_image: its other
/// decoders are not trusted (the system one overflows its buffer on a 16-bit PPM:
/// fuzz/regressions/pgm_loader/ppm16_overflow).
inline bool hasPngSignature(const std::string& bytes) {
  static const char kSignature[] = "\x89PNG\r\n\x1a\n";
  return bytes.size() >= 8 && bytes.compare(0, 8, kSignature, 8) == 0;
}

}  // namespace terracut
