#include "render/image.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "core/error.h"
#include "core/file_write.h"
#include "core/png_header.h"

namespace terracut {

Image::Image(int w, int h, uint8_t r, uint8_t g, uint8_t b) : width(w), height(h) {
  if (w <= 0 || h <= 0)
    throw Error("Image: size must be positive, got " + std::to_string(w) + "x" +
                std::to_string(h));
  rgb.resize(static_cast<size_t>(w) * h * 3);
  for (size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = r;
    rgb[i + 1] = g;
    rgb[i + 2] = b;
  }
}

Image readPng(const std::string& path) {
  // Say what is there, in the scene loader's words for its assets (scene/scene_values.cpp): a
  // folder opened as a stream gave a huge tellg, "larger than 1 GiB"; a FIFO blocked in open.
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(st)) throw Error("cannot read image '" + path + "': is a folder, not a file");
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw Error("cannot read image '" + path + "': is not a regular file (a device, pipe or socket)");
  // The file whole (bounded), so that the checks below and the decoder read the same bytes.
  errno = 0;
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) {
    const int err = errno;
    throw Error("cannot read image '" + path + "': cannot open the file" +
                (err != 0 ? std::string(" (") + std::strerror(err) + ")" : std::string()));
  }
  const std::streamoff size = f.tellg();
  if (size > (std::streamoff(1) << 30)) throw Error("cannot read image '" + path + "': larger than 1 GiB");
  f.seekg(0);
  std::string bytes(size_t(std::max<std::streamoff>(size, 0)), '\0');
  f.read(bytes.data(), std::streamsize(bytes.size()));
  // PNG only (core/png_header.h): `compare` read any format stb_image knows until 2026-12-24.
  if (!hasPngSignature(bytes))
    throw Error("cannot read image '" + path + "': not a PNG file");
  if (const std::string bad = pngCorruptChunk(bytes); !bad.empty()) throw Error("cannot read image '" + path + "': " + bad);
  const auto* buf = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int len = int(bytes.size());
  int w = 0, h = 0, comp = 0;
  // The decoder allocates what the header claims: at most kMaxImagePixels, and no more than
  // zlib's ratio lets the file hold.
  if (stbi_info_from_memory(buf, len, &w, &h, &comp) &&
      (double(w) * h > kMaxImagePixels || double(w) * h > kMaxPngPixelsPerByte * double(bytes.size()))) {
    throw Error("cannot read image '" + path + "': its header claims " + std::to_string(w) + " x " + std::to_string(h) +
                " pixels, more than " +
                (double(w) * h > kMaxImagePixels ? std::string("the 4 x 4096 x 4096 this reader takes")
                                                 : "its " + std::to_string(bytes.size()) + " bytes can hold"));
  }
  // stb converts grey / grey+alpha / RGB / RGBA to the channels asked for: 4 when the file has
  // alpha (stbi_info's comp 2 or 4, or a tRNS chunk, which stbi_info does not count), else 3.
  const bool has_alpha = comp == 2 || comp == 4 || pngHasTransparency(bytes);
  const int channels = has_alpha ? 4 : 3;
  unsigned char* data = stbi_load_from_memory(buf, len, &w, &h, &comp, channels);
  if (!data) {
    // A file cut short (a copy or a download that stopped) is named as such: stb_image's reason
    // was a fragment of the chunk it stopped in ("IDA") or a wrong one ("1/2/4/8/16-bit only").
    if (const std::string cut = pngTruncation(bytes); !cut.empty())
      throw Error("cannot read image '" + path + "': " + cut);
    const char* why = stbi_failure_reason();
    // stb gives no reason (an empty one) for some corrupt files, a truncated PNG among them.
    throw Error("cannot read image '" + path + "': " + (why && *why ? why : "not a readable image (truncated or corrupt?)"));
  }
  Image img;
  img.width = w;
  img.height = h;
  const size_t n = static_cast<size_t>(w) * h;
  if (!has_alpha) {
    img.rgb.assign(data, data + n * 3);
  } else {
    img.rgb.resize(n * 3);
    img.alpha.resize(n);
    bool opaque = true;
    for (size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) img.rgb[3 * i + size_t(c)] = data[4 * i + size_t(c)];
      img.alpha[i] = data[4 * i + 3];
      opaque = opaque && img.alpha[i] == 255;
    }
    if (opaque) img.alpha.clear();  // the same image as one without alpha
  }
  stbi_image_free(data);
  return img;
}

void writePng(const std::string& path, const Image& image) {
  const size_t n = image.empty() ? 0 : static_cast<size_t>(image.width) * image.height;
  if (image.empty() || image.rgb.size() != n * 3 || (!image.alpha.empty() && image.alpha.size() != n))
    throw Error("writePng '" + path + "': image is empty or its buffer does not match " +
                std::to_string(image.width) + "x" + std::to_string(image.height));
  // Encoded in memory, then written by writeFileAtomic (a temporary next to the target,
  // renamed over it, so rename() stays on one file system and is atomic; the pid keeps
  // concurrent writers apart). stbi_write_png's own file output ignores fwrite's and
  // fclose's results: on a full disk it left a truncated PNG and reported success.
  std::string bytes;
  std::vector<uint8_t> rgba;  // interleaved for stb when the image has alpha
  if (!image.alpha.empty()) {
    rgba.resize(n * 4);
    for (size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) rgba[4 * i + size_t(c)] = image.rgb[3 * i + size_t(c)];
      rgba[4 * i + 3] = image.alpha[i];
    }
  }
  const int channels = image.alpha.empty() ? 3 : 4;
  const int ok = stbi_write_png_to_func(
      [](void* context, void* data, int size) {
        static_cast<std::string*>(context)->append(static_cast<const char*>(data), size_t(size));
      },
      &bytes, image.width, image.height, channels, channels == 3 ? image.rgb.data() : rgba.data(),
      image.width * channels);
  if (!ok) throw OutputError("cannot encode image '" + path + "' as PNG (out of memory)");
  writeFileAtomic(path, bytes);
}

}  // namespace terracut
