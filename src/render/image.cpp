#include "render/image.h"

#include <stb_image.h>
#include <stb_image_write.h>
#include <unistd.h>

#include <filesystem>
#include <system_error>

#include "core/error.h"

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
  int w = 0, h = 0, comp = 0;
  // Asking for 3 channels makes stb convert grey / grey+alpha / RGBA to RGB for us.
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &comp, 3);
  if (!data) {
    const char* why = stbi_failure_reason();
    // stb gives no reason (an empty one) for some corrupt files, a truncated PNG among them.
    throw Error("cannot read image '" + path + "': " + (why && *why ? why : "not a readable image (truncated or corrupt?)"));
  }
  Image img;
  img.width = w;
  img.height = h;
  img.rgb.assign(data, data + static_cast<size_t>(w) * h * 3);
  stbi_image_free(data);
  return img;
}

void writePng(const std::string& path, const Image& image) {
  if (image.empty() || image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3)
    throw Error("writePng '" + path + "': image is empty or its buffer does not match " +
                std::to_string(image.width) + "x" + std::to_string(image.height));
  // The temporary lives next to the target so that rename() stays on one file system and
  // is atomic; the pid keeps concurrent writers (parallel ctest) from sharing it.
  const std::string tmp = path + ".tmp" + std::to_string(static_cast<long>(::getpid()));
  const int ok = stbi_write_png(tmp.c_str(), image.width, image.height, 3, image.rgb.data(),
                                image.width * 3);
  if (!ok) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw Error("cannot write image '" + path + "' (temporary '" + tmp + "')");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ec2;
    std::filesystem::remove(tmp, ec2);
    throw Error("cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
  }
}

}  // namespace terracut
