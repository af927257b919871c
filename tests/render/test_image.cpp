// Tests for render/image.h: PNG round trip, atomic writes, error messages.
#include <doctest/doctest.h>
#include <stb_image_write.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "core/error.h"
#include "core/png_header.h"
#include "render/image.h"

namespace fs = std::filesystem;
using terracut::Image;

namespace {

fs::path scratchDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("terracut_test_image_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Every pixel distinct in at least one channel, so any swap or flip shows.
Image pattern(int w, int h) {
  Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = img.pixel(x, y);
      p[0] = static_cast<uint8_t>(x * 7 + y);
      p[1] = static_cast<uint8_t>(y * 11);
      p[2] = static_cast<uint8_t>((x * y) ^ 0x5a);
    }
  return img;
}

}  // namespace

TEST_CASE("image: constructor fills one colour and rejects empty sizes") {
  Image img(3, 2, 10, 20, 30);
  CHECK(img.rgb.size() == 18);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) {
      CHECK(img.pixel(x, y)[0] == 10);
      CHECK(img.pixel(x, y)[1] == 20);
      CHECK(img.pixel(x, y)[2] == 30);
    }
  CHECK_THROWS_AS(Image(0, 5), terracut::Error);
  CHECK(Image().empty());
}

TEST_CASE("image: PNG round trip is byte-identical and leaves no temporary behind") {
  const fs::path dir = scratchDir("roundtrip");
  const Image img = pattern(37, 23);
  const std::string path = (dir / "a.png").string();
  terracut::writePng(path, img);
  const Image back = terracut::readPng(path);
  CHECK(back.width == 37);
  CHECK(back.height == 23);
  CHECK(back == img);
  // Top row first: pixel (5, 0) keeps its value.
  CHECK(back.pixel(5, 0)[0] == 35);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++files;
    CHECK(e.path().filename() == "a.png");
  }
  CHECK(files == 1);
  // Overwriting an existing file works (rename replaces it).
  terracut::writePng(path, Image(4, 4, 1, 2, 3));
  CHECK(terracut::readPng(path) == Image(4, 4, 1, 2, 3));
  fs::remove_all(dir);
}

TEST_CASE("image: RGBA and grey PNGs are read as RGB, with the alpha channel kept when it is not all 255") {
  const fs::path dir = scratchDir("channels");
  const unsigned char rgba[] = {255, 0, 0, 10, 0, 255, 0, 200};
  REQUIRE(stbi_write_png((dir / "rgba.png").c_str(), 2, 1, 4, rgba, 8));
  const Image a = terracut::readPng((dir / "rgba.png").string());
  REQUIRE(a.width == 2);
  CHECK(a.pixel(0, 0)[0] == 255);
  CHECK(a.pixel(0, 0)[1] == 0);
  CHECK(a.pixel(1, 0)[1] == 255);
  REQUIRE(a.alpha.size() == 2);
  CHECK(a.alpha[0] == 10);
  CHECK(a.alpha[1] == 200);
  // Written back with its alpha, read back the same.
  terracut::writePng((dir / "back.png").string(), a);
  CHECK(terracut::readPng((dir / "back.png").string()) == a);
  // Grey + alpha: the grey in every channel, the alpha kept.
  const unsigned char grey_alpha[] = {128, 0, 64, 255};
  REQUIRE(stbi_write_png((dir / "ga.png").c_str(), 2, 1, 2, grey_alpha, 4));
  const Image ga = terracut::readPng((dir / "ga.png").string());
  REQUIRE(ga.alpha.size() == 2);
  CHECK(ga.alpha[0] == 0);
  CHECK(ga.alpha[1] == 255);
  for (int c = 0; c < 3; ++c) CHECK(ga.pixel(0, 0)[c] == 128);
  // Alpha 255 throughout is the image without alpha: equal to the RGB one.
  const unsigned char opaque[] = {1, 2, 3, 255, 4, 5, 6, 255};
  REQUIRE(stbi_write_png((dir / "opaque.png").c_str(), 2, 1, 4, opaque, 8));
  const Image o = terracut::readPng((dir / "opaque.png").string());
  CHECK(o.alpha.empty());
  Image rgb(2, 1, 1, 2, 3);
  rgb.pixel(1, 0)[0] = 4;
  rgb.pixel(1, 0)[1] = 5;
  rgb.pixel(1, 0)[2] = 6;
  CHECK(o == rgb);
  const unsigned char grey[] = {0, 128, 255};
  REQUIRE(stbi_write_png((dir / "grey.png").c_str(), 3, 1, 1, grey, 3));
  const Image g = terracut::readPng((dir / "grey.png").string());
  for (int c = 0; c < 3; ++c) CHECK(g.pixel(1, 0)[c] == 128);
  CHECK(g.alpha.empty());
  fs::remove_all(dir);
}

TEST_CASE("image: a tRNS key colour is alpha 0, and a chunk whose CRC fails is refused as corrupt") {
  // stbi_info counts a grey or RGB image with a tRNS chunk as 1 or 3 channels, so readPng
  // asked for 3 and the transparency was dropped (a transparent frame matched an opaque one);
  // stb_image checks no CRC, so a flipped byte decoded as other pixels.
  CHECK(terracut::pngCrc("123456789", 9) == 0xCBF43926u);  // the CRC-32 check value
  CHECK(terracut::pngCrc("IEND", 4) == 0xAE426082u);       // every PNG's last four bytes
  const fs::path dir = scratchDir("trns_crc");
  const unsigned char grey[] = {128, 64};
  REQUIRE(stbi_write_png((dir / "grey.png").c_str(), 2, 1, 1, grey, 2));
  std::ifstream in(dir / "grey.png", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  REQUIRE(bytes.substr(12, 4) == "IHDR");
  auto be32 = [](std::uint32_t v) {
    return std::string{char(v >> 24), char((v >> 16) & 255), char((v >> 8) & 255), char(v & 255)};
  };
  const std::string body = std::string("tRNS") + '\0' + char(128);  // grey 128 transparent
  const std::string trns = be32(2) + body + be32(terracut::pngCrc(body.data(), body.size()));
  const size_t after_ihdr = 8 + 12 + 13;
  auto write = [&](const std::string& name, const std::string& b) {
    std::ofstream(dir / name, std::ios::binary) << b;
    return (dir / name).string();
  };
  const Image t = terracut::readPng(write("trns.png", bytes.substr(0, after_ihdr) + trns + bytes.substr(after_ihdr)));
  REQUIRE(t.alpha.size() == 2);
  CHECK(t.alpha[0] == 0);
  CHECK(t.alpha[1] == 255);
  for (int c = 0; c < 3; ++c) CHECK(t.pixel(1, 0)[c] == 64);
  // One byte of the image data flipped: its IDAT chunk's CRC no longer matches.
  std::string flipped = bytes;
  const size_t idat = flipped.find("IDAT");
  REQUIRE(idat != std::string::npos);
  flipped[idat + 6] = char(flipped[idat + 6] ^ 0x10);
  const std::string path = write("flipped.png", flipped);
  const std::string want = "corrupt: its IDAT chunk at byte " + std::to_string(idat - 4) + " fails its CRC check";
  CHECK_THROWS_WITH_AS(terracut::readPng(path), doctest::Contains(want.c_str()), terracut::Error);
  fs::remove_all(dir);
}

TEST_CASE("image: errors name the path") {
  const fs::path dir = scratchDir("errors");
  const std::string missing = (dir / "nope.png").string();
  try {
    terracut::readPng(missing);
    FAIL("readPng of a missing file did not throw");
  } catch (const terracut::Error& e) {
    CHECK(std::string(e.what()).find(missing) != std::string::npos);
  }
  // Not a PNG.
  { std::FILE* f = std::fopen((dir / "text.png").c_str(), "w"); std::fputs("hello", f); std::fclose(f); }
  CHECK_THROWS_AS(terracut::readPng((dir / "text.png").string()), terracut::Error);
  // Unwritable target: a runtime failure (OutputError, not the bad-input Error) naming it and
  // the OS's reason; no temporary is left.
  const std::string bad = (dir / "no_such_dir" / "x.png").string();
  try {
    terracut::writePng(bad, Image(2, 2));
    FAIL("writePng into a missing directory did not throw");
  } catch (const terracut::OutputError& e) {
    CHECK(std::string(e.what()).find(bad) != std::string::npos);
    CHECK(std::string(e.what()).find("No such file or directory") != std::string::npos);
  }
  CHECK_THROWS_AS(terracut::writePng((dir / "e.png").string(), Image()), terracut::Error);
  CHECK_FALSE(fs::exists(dir / "e.png"));
  fs::remove_all(dir);
}

namespace {
std::string fileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void putFile(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}
/// A PNG's bytes with its IHDR width and height (big-endian at bytes 16 and 20) set to w x h.
std::string withSize(std::string png, uint32_t w, uint32_t h) {
  for (int b = 0; b < 4; ++b) {
    png[size_t(16 + b)] = char((w >> (24 - 8 * b)) & 255);
    png[size_t(20 + b)] = char((h >> (24 - 8 * b)) & 255);
  }
  // The IHDR's CRC over its new data: a claim that is only a claim, not a corrupt chunk.
  const std::uint32_t crc = terracut::pngCrc(png.data() + 12, 4 + 13);
  for (int b = 0; b < 4; ++b) png[size_t(29 + b)] = char((crc >> (24 - 8 * b)) & 255);
  return png;
}
std::string errorOf(const fs::path& p) {
  try {
    (void)terracut::readPng(p.string());
  } catch (const terracut::Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("image: readPng takes PNG only, and no more pixels than it may decode") {
  const fs::path dir = scratchDir("limits");
  // A 16-bit PPM, which the system stb_image reads past its buffer (heap-buffer-overflow under
  // ASan; fuzz/regressions/pgm_loader/ppm16_overflow): refused before stb sees it.
  putFile(dir / "ppm16.png", std::string("P6\n2 2\n510\n0 128\n255 642", 24));
  CHECK(errorOf(dir / "ppm16.png").find("not a PNG") != std::string::npos);
  // A real PNG whose header claims 9000 x 9000 (above 4 x 4096^2), padded so that the file
  // could hold them at zlib's ratio: refused before decoding, naming the size.
  terracut::writePng((dir / "small.png").string(), Image(4, 4, 9, 9, 9));
  const std::string png = fileBytes(dir / "small.png");
  REQUIRE(png.size() > 24);
  putFile(dir / "huge.png", withSize(png, 9000, 9000) + std::string(80000, '\0'));
  const std::string huge = errorOf(dir / "huge.png");
  CHECK(huge.find("9000 x 9000") != std::string::npos);
  CHECK(huge.find("4 x 4096 x 4096") != std::string::npos);
  // 5000 x 5000 in a file of under 100 bytes: more than the file can hold.
  putFile(dir / "claim.png", withSize(png, 5000, 5000));
  CHECK(errorOf(dir / "claim.png").find("bytes can hold") != std::string::npos);
  // At the limit's side: the small PNG itself still reads.
  CHECK(terracut::readPng((dir / "small.png").string()) == Image(4, 4, 9, 9, 9));
  fs::remove_all(dir);
}
