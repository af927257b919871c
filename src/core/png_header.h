// What the project's PNG readers check before the system stb_image decodes a file: the
// heightmap loader and its memory estimate (levelset/terrain.cpp) and readPng (render/image.cpp,
// behind `terracut compare` and the render reference checks). docs/hostile_input.md, "Limits".
#pragma once

#include <cstddef>
#include <cstdint>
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

/// What is missing when a PNG's chunks (length, type, data, CRC; PNG specification 5.3) run
/// past the end of `bytes` before its IEND chunk: "" when they do not, else e.g. "truncated:
/// its IDAT chunk at byte 33 needs 16349 bytes, the file ends 7 bytes into it". For a message
/// once the decoder has refused the file (stb_image then says "IDA", or "1/2/4/8/16-bit only"
/// for a file cut inside its header). A length above 2^31 - 1 is left to the decoder.
inline std::string pngTruncation(const std::string& bytes) {
  if (!hasPngSignature(bytes)) return "";
  std::size_t at = 8;
  while (true) {
    const std::size_t left = bytes.size() - at;
    if (left == 0) return "truncated: the file ends at byte " + std::to_string(at) + ", before its IEND chunk";
    if (left < 8)
      return "truncated: the file ends " + std::to_string(left) + " bytes into the chunk header at byte " +
             std::to_string(at);
    std::uint32_t length = 0;
    for (int i = 0; i < 4; ++i) length = (length << 8) | static_cast<unsigned char>(bytes[at + i]);
    if (length > 0x7fffffffu) return "";
    std::string type = bytes.substr(at + 4, 4);
    for (char& c : type)
      if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'))) c = '?';
    const std::size_t need = 12 + std::size_t(length);
    if (left < need)
      return "truncated: its " + type + " chunk at byte " + std::to_string(at) + " needs " + std::to_string(need) +
             " bytes, the file ends " + std::to_string(left) + " bytes into it";
    if (type == "IEND") return "";
    at += need;
  }
}

/// CRC-32 as PNG computes it over a chunk's type and data (ISO 3309, reflected polynomial
/// 0xEDB88320, initial and final XOR 0xFFFFFFFF; PNG specification 5.5). crc("123456789") is
/// 0xCBF43926.
inline std::uint32_t pngCrc(const char* data, std::size_t n) {
  struct Table {
    std::uint32_t v[256];
    Table() {
      for (std::uint32_t i = 0; i < 256; ++i) {
        std::uint32_t c = i;
        for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        v[i] = c;
      }
    }
  };
  static const Table table;
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = table.v[(c ^ static_cast<unsigned char>(data[i])) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

/// The first chunk before IEND whose stored CRC does not match its type and data: "" when
/// there is none (or the chunks run past the file, which pngTruncation names), else e.g.
/// "corrupt: its IHDR chunk at byte 8 fails its CRC check". stb_image checks no CRC: a byte
/// flipped in a reference frame decoded as other pixels, a false mismatch, and one flipped in
/// a heightmap as other ground.
inline std::string pngCorruptChunk(const std::string& bytes) {
  if (!hasPngSignature(bytes)) return "";
  std::size_t at = 8;
  while (bytes.size() - at >= 12) {
    std::uint32_t length = 0, stored = 0;
    for (int i = 0; i < 4; ++i) length = (length << 8) | static_cast<unsigned char>(bytes[at + i]);
    if (length > 0x7fffffffu || bytes.size() - at - 12 < length) return "";
    for (int i = 0; i < 4; ++i) stored = (stored << 8) | static_cast<unsigned char>(bytes[at + 8 + length + i]);
    std::string type = bytes.substr(at + 4, 4);
    if (pngCrc(bytes.data() + at + 4, 4 + std::size_t(length)) != stored) {
      for (char& c : type)
        if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'))) c = '?';
      return "corrupt: its " + type + " chunk at byte " + std::to_string(at) + " fails its CRC check";
    }
    if (type == "IEND") return "";
    at += 12 + std::size_t(length);
  }
  return "";
}

/// Whether a tRNS chunk comes before the image data: a key colour made transparent in a grey
/// or RGB image, or the palette's alphas. stb_image's header query counts such an image's
/// channels without it (grey 1, RGB 3), so its transparency was dropped by a reader asking for
/// as many channels as that.
inline bool pngHasTransparency(const std::string& bytes) {
  if (!hasPngSignature(bytes)) return false;
  std::size_t at = 8;
  while (bytes.size() - at >= 12) {
    std::uint32_t length = 0;
    for (int i = 0; i < 4; ++i) length = (length << 8) | static_cast<unsigned char>(bytes[at + i]);
    const std::string type = bytes.substr(at + 4, 4);
    if (type == "tRNS") return true;
    if (type == "IDAT" || type == "IEND" || length > 0x7fffffffu || bytes.size() - at - 12 < length) return false;
    at += 12 + std::size_t(length);
  }
  return false;
}

}  // namespace terracut
