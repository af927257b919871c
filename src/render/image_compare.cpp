#include "render/image_compare.h"

#include <algorithm>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace terracut {

namespace {

void validate(const CompareOptions& o) {
  if (o.tol < 0 || o.tol > 255)
    throw Error("compare: tol must be in 0..255, got " + std::to_string(o.tol));
  if (!(o.max_fraction >= 0.0 && o.max_fraction <= 1.0))
    throw Error("compare: max_fraction must be in [0, 1], got " + std::to_string(o.max_fraction));
}

}  // namespace

CompareResult compareImages(const Image& a, const Image& b, const CompareOptions& options) {
  validate(options);
  CompareResult r;
  r.options = options;
  r.width_a = a.width;
  r.height_a = a.height;
  r.width_b = b.width;
  r.height_b = b.height;
  r.size_match = a.width == b.width && a.height == b.height && !a.empty();
  if (!r.size_match) {
    r.differing_fraction = 1.0;
    r.match = false;
    return r;
  }
  const size_t n = static_cast<size_t>(a.width) * a.height;
  long long sum = 0;  // exact integer sum, so mean_diff does not depend on summation order
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* pa = &a.rgb[3 * i];
    const uint8_t* pb = &b.rgb[3 * i];
    // Alpha is a fourth channel (255 in an image without one): an opaque pixel and the same
    // colour fully transparent differ by 255.
    int d = std::abs(int(a.opacity(i)) - int(b.opacity(i)));
    for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(pa[c]) - int(pb[c])));
    sum += d;
    r.max_diff = std::max(r.max_diff, d);
    if (d > options.tol) ++r.differing_pixels;
  }
  r.mean_diff = double(sum) / double(n);
  r.differing_fraction = double(r.differing_pixels) / double(n);
  r.match = r.differing_fraction <= options.max_fraction;
  return r;
}

std::string CompareResult::json() const {
  nlohmann::ordered_json j;
  j["width"] = width_a;
  j["height"] = height_a;
  j["max_diff"] = max_diff;
  j["mean_diff"] = mean_diff;
  j["differing_fraction"] = differing_fraction;
  j["tol"] = options.tol;
  j["max_fraction"] = options.max_fraction;
  j["match"] = match;
  if (!size_match) {
    j["size_mismatch"] = true;
    j["size_a"] = {width_a, height_a};
    j["size_b"] = {width_b, height_b};
  }
  return j.dump();
}

Image diffImage(const Image& a, const Image& b, int gain) {
  if (a.width != b.width || a.height != b.height || a.empty())
    throw Error("diffImage: sizes differ (" + std::to_string(a.width) + "x" +
                std::to_string(a.height) + " vs " + std::to_string(b.width) + "x" +
                std::to_string(b.height) + ")");
  Image d(a.width, a.height);
  const bool alpha = !a.alpha.empty() || !b.alpha.empty();
  for (size_t i = 0; i < a.rgb.size(); ++i) {
    // An opacity difference shows in all three channels (the diff image itself is opaque).
    const int da = alpha ? std::abs(int(a.opacity(i / 3)) - int(b.opacity(i / 3))) : 0;
    d.rgb[i] = static_cast<uint8_t>(std::min(255, gain * std::max(da, std::abs(int(a.rgb[i]) - int(b.rgb[i])))));
  }
  return d;
}

}  // namespace terracut
