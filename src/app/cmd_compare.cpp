// terracut compare A.png B.png [--tol T] [--max-fraction F] [--diff OUT.png]
//
// Prints one JSON line (render/image_compare.h: width, height, max_diff, mean_diff,
// differing_fraction, tol, max_fraction, match). Exit codes:
//   0  the images match: same size and at most F of the pixels differ by more than T
//   1  they do not match; a size mismatch is a mismatch too (JSON with "size_mismatch",
//      a message on stderr naming both sizes, no diff image)
//   2  bad input: unreadable or missing file, unknown flag, bad number (message on stderr)
// Defaults: T = 8 (of 255, per pixel, largest channel difference), F = 0.01.
// --diff writes |A - B| x 4 per channel (clamped) as a PNG, atomically.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "app/commands.h"
#include "core/error.h"
#include "render/image.h"
#include "render/image_compare.h"

namespace terracut::app {

namespace {

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: terracut compare A.png B.png [--tol T] [--max-fraction F] [--diff OUT.png]\n"
               "  a pixel differs when max over R,G,B of |a-b| > T (0..255, default 8);\n"
               "  the images match when the fraction of differing pixels <= F (default 0.01).\n"
               "  exit 0 match, 1 mismatch (a size mismatch included), 2 bad input.\n");
}

double parseNumber(const std::string& flag, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0')
    throw Error("compare: " + flag + " expects a number, got '" + text + "'");
  return v;
}

}  // namespace

int cmdCompare(int argc, char** argv) {
  std::vector<std::string> files;
  CompareOptions opt;
  std::string diff_path;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) throw Error("compare: " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--tol") {
      const double t = parseNumber(a, value());
      if (t != static_cast<int>(t) || t < 0 || t > 255)
        throw Error("compare: --tol must be an integer in 0..255, got " + std::string(argv[i]));
      opt.tol = static_cast<int>(t);
    } else if (a == "--max-fraction") {
      opt.max_fraction = parseNumber(a, value());
    } else if (a == "--diff") {
      diff_path = value();
    } else if (a.size() > 1 && a[0] == '-') {
      std::fprintf(stderr, "terracut compare: unknown option '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (files.size() != 2) {
    std::fprintf(stderr, "terracut compare: expected two images, got %zu\n", files.size());
    usage(stderr);
    return 2;
  }
  const Image img_a = readPng(files[0]);
  const Image img_b = readPng(files[1]);
  const CompareResult r = compareImages(img_a, img_b, opt);
  std::printf("%s\n", r.json().c_str());
  if (!r.size_match) {
    std::fprintf(stderr, "terracut compare: sizes differ: %s is %dx%d, %s is %dx%d%s\n",
                 files[0].c_str(), img_a.width, img_a.height, files[1].c_str(), img_b.width,
                 img_b.height, diff_path.empty() ? "" : " (no diff image written)");
    return 1;
  }
  if (!diff_path.empty()) writePng(diff_path, diffImage(img_a, img_b));
  return r.match ? 0 : 1;
}

}  // namespace terracut::app
