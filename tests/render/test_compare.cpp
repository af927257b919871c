// Tests for render/image_compare.h, render/reference_check.h and `terracut compare`.
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/error.h"
#include "render/image.h"
#include "render/image_compare.h"
#include "render/reference_check.h"

namespace fs = std::filesystem;
using namespace terracut;

namespace {

fs::path scratchDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("terracut_test_compare_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST_CASE("compare: identical images match with zero difference") {
  const Image a(10, 10, 50, 60, 70);
  const CompareResult r = compareImages(a, a);
  CHECK(r.size_match);
  CHECK(r.max_diff == 0);
  CHECK(r.mean_diff == 0.0);
  CHECK(r.differing_pixels == 0);
  CHECK(r.match);
}

TEST_CASE("compare: a pixel differs only when its largest channel difference exceeds tol") {
  const Image a(10, 10, 100, 100, 100);
  Image b = a;
  b.pixel(3, 4)[1] = 108;  // green only, exactly tol = 8: not different
  b.pixel(7, 1)[2] = 91;   // blue only, 9 > 8: different
  b.pixel(0, 0)[0] = 103;  // red +3 and green -5: max over channels is 5
  b.pixel(0, 0)[1] = 95;
  const CompareResult r = compareImages(a, b, {8, 0.01});
  CHECK(r.max_diff == 9);
  CHECK(r.differing_pixels == 1);
  CHECK(r.differing_fraction == doctest::Approx(0.01).scale(0).epsilon(1e-12));
  CHECK(r.mean_diff == doctest::Approx((8.0 + 9.0 + 5.0) / 100.0).scale(0).epsilon(1e-12));
  CHECK(r.match);  // 1 % differing <= 1 %
}

TEST_CASE("compare: match flips exactly above max_fraction") {
  const Image a(10, 10);
  Image b = a;
  b.pixel(1, 1)[0] = 200;
  b.pixel(2, 2)[0] = 200;
  CHECK(compareImages(a, b, {8, 0.02}).match);  // 2/100 <= 0.02
  b.pixel(3, 3)[0] = 200;
  const CompareResult r = compareImages(a, b, {8, 0.02});
  CHECK(r.differing_pixels == 3);
  CHECK_FALSE(r.match);
  CHECK(r.max_diff == 200);
  CHECK(compareImages(a, b, {200, 0.0}).match);  // 200 is not > 200
}

TEST_CASE("compare: size mismatch is a non-match, invalid options throw") {
  const CompareResult r = compareImages(Image(4, 4), Image(4, 5));
  CHECK_FALSE(r.size_match);
  CHECK_FALSE(r.match);
  CHECK(r.differing_fraction == 1.0);
  const auto j = nlohmann::json::parse(r.json());
  CHECK(j["size_mismatch"] == true);
  CHECK(j["size_b"][1] == 5);
  CHECK_THROWS_AS(compareImages(Image(2, 2), Image(2, 2), {-1, 0.01}), Error);
  CHECK_THROWS_AS(compareImages(Image(2, 2), Image(2, 2), {8, 1.5}), Error);
  CHECK_THROWS_AS(diffImage(Image(2, 2), Image(3, 2)), Error);
}

TEST_CASE("compare: JSON line carries every documented field") {
  Image a(4, 2, 0, 0, 0), b(4, 2, 0, 0, 0);
  b.pixel(0, 0)[0] = 40;
  const auto j = nlohmann::json::parse(compareImages(a, b, {8, 0.1}).json());
  CHECK(j["width"] == 4);
  CHECK(j["height"] == 2);
  CHECK(j["max_diff"] == 40);
  CHECK(j["mean_diff"].get<double>() == doctest::Approx(5.0).scale(0).epsilon(1e-12));
  CHECK(j["differing_fraction"].get<double>() == doctest::Approx(0.125).scale(0).epsilon(1e-12));
  CHECK(j["tol"] == 8);
  CHECK(j["max_fraction"].get<double>() == doctest::Approx(0.1).scale(0));
  CHECK(j["match"] == false);
  CHECK_FALSE(j.contains("size_mismatch"));
}

TEST_CASE("compare: diff image is |a-b| x 4 per channel, clamped") {
  Image a(2, 1, 10, 10, 10), b(2, 1, 10, 10, 10);
  b.pixel(0, 0)[0] = 15;   // 5 * 4 = 20
  b.pixel(1, 0)[2] = 200;  // 190 * 4 -> 255
  const Image d = diffImage(a, b);
  CHECK(d.pixel(0, 0)[0] == 20);
  CHECK(d.pixel(0, 0)[1] == 0);
  CHECK(d.pixel(1, 0)[2] == 255);
  CHECK(diffImage(a, b, 1).pixel(1, 0)[2] == 190);
}

TEST_CASE("compare: alpha is a fourth channel, 255 in an image without one") {
  // The same colours, opaque (no alpha channel) against fully transparent: the largest channel
  // difference is the opacity's, 255 (until 2026-12-25 alpha was dropped: max_diff 0, a match).
  const Image opaque(4, 2, 30, 40, 50);
  Image clear = opaque;
  clear.alpha.assign(8, 0);
  CompareResult r = compareImages(opaque, clear);
  CHECK(r.max_diff == 255);
  CHECK(r.differing_pixels == 8);
  CHECK_FALSE(r.match);
  // Alpha 255 written out is the opaque image: no difference.
  Image full = opaque;
  full.alpha.assign(8, 255);
  r = compareImages(opaque, full);
  CHECK(r.max_diff == 0);
  CHECK(r.match);
  // One pixel half transparent (alpha 127): 128 in that pixel alone, 1 of 8 differs; the diff
  // image shows it in every channel (x 4, clamped), and nothing elsewhere.
  Image half = opaque;
  half.alpha.assign(8, 255);
  half.alpha[5] = 127;  // pixel (1, 1)
  r = compareImages(opaque, half, CompareOptions{8, 0.2});
  CHECK(r.max_diff == 128);
  CHECK(r.differing_pixels == 1);
  CHECK(r.mean_diff == 16.0);  // 128 / 8, exact in binary
  CHECK(r.match);  // 1/8 <= 0.2
  const Image d = diffImage(opaque, half, 1);
  CHECK(d.alpha.empty());
  for (int c = 0; c < 3; ++c) {
    CHECK(d.pixel(1, 1)[c] == 128);
    CHECK(d.pixel(0, 1)[c] == 0);
  }
  // A colour difference larger than the opacity's wins in its channel.
  half.pixel(1, 1)[0] = 230;  // |30 - 230| = 200 > 128
  CHECK(diffImage(opaque, half, 1).pixel(1, 1)[0] == 200);
  CHECK(diffImage(opaque, half, 1).pixel(1, 1)[1] == 128);
}

TEST_CASE("compare: reference check writes candidate and diff, and updates on request") {
  const fs::path dir = scratchDir("refcheck");
  const std::string refs = (dir / "refs").string();
  const std::string fails = (dir / "fails").string();
  const std::string cmd = "TERRACUT_UPDATE_REFERENCES=1 ctest -R x";
  // Restore the caller's setting afterwards: the same process may run the regression tests.
  const char* saved_env = std::getenv("TERRACUT_UPDATE_REFERENCES");
  const std::string saved = saved_env ? saved_env : "";
  const bool had = saved_env != nullptr;
  ::unsetenv("TERRACUT_UPDATE_REFERENCES");
  Image img(8, 8, 30, 40, 50);

  // Missing reference: a failure that writes the candidate.
  ReferenceCheck c = checkReference("scene", img, refs, fails, {}, cmd);
  CHECK_FALSE(c.passed);
  CHECK(c.missing);
  CHECK(fs::exists(c.candidate_path));
  CHECK(readPng(c.candidate_path) == img);
  CHECK(c.message.find(cmd) != std::string::npos);
  CHECK_FALSE(fs::exists(fs::path(refs) / "scene.png"));

  // Explicit update writes the reference and passes.
  ::setenv("TERRACUT_UPDATE_REFERENCES", "1", 1);
  c = checkReference("scene", img, refs, fails, {}, cmd);
  ::unsetenv("TERRACUT_UPDATE_REFERENCES");
  CHECK(c.passed);
  CHECK(c.updated);
  CHECK(readPng((fs::path(refs) / "scene.png").string()) == img);

  // Same image passes; a changed one fails with a diff image.
  CHECK(checkReference("scene", img, refs, fails, {}, cmd).passed);
  Image changed = img;
  for (int x = 0; x < 8; ++x) changed.pixel(x, 3)[0] = 255;  // 8 of 64 pixels
  c = checkReference("scene", changed, refs, fails, {8, 0.1}, cmd);
  CHECK_FALSE(c.passed);
  CHECK(c.result.differing_pixels == 8);
  REQUIRE(fs::exists(c.diff_path));
  CHECK(readPng(c.diff_path).pixel(0, 3)[0] == 255);
  CHECK(readPng(c.diff_path).pixel(0, 2)[0] == 0);
  // A per-test tolerance lets the same change pass.
  CHECK(checkReference("scene", changed, refs, fails, {8, 0.125}, cmd).passed);
  // "0" does not count as a request.
  ::setenv("TERRACUT_UPDATE_REFERENCES", "0", 1);
  CHECK_FALSE(updateReferencesRequested());
  ::unsetenv("TERRACUT_UPDATE_REFERENCES");
  if (had) ::setenv("TERRACUT_UPDATE_REFERENCES", saved.c_str(), 1);
  fs::remove_all(dir);
}
