// Per-pixel comparison of two images with a threshold and a tolerated fraction of
// differing pixels, the scheme of Blender's render tests (`idiff -fail 0.016 -failpercent 1`).
//
// The per-pixel difference is the largest channel difference max_c |a_c - b_c| in 0..255, over
// R, G, B and alpha (255 for an image without an alpha channel).
// A pixel differs when that difference is > tol; the images match when they have the same
// size and the fraction of differing pixels is <= max_fraction. Defaults: tol = 8 (about
// 3 % of full scale, which absorbs the last-bit noise of MSAA resolves and shading changes
// too small to see, yet catches any moved edge) and max_fraction = 0.01 (1 % of the pixels,
// as Blender's -failpercent 1).
#pragma once

#include <string>

#include "render/image.h"

namespace terracut {

struct CompareOptions {
  int tol = 8;                ///< per-pixel threshold on max_c |a_c - b_c| [0..255]
  double max_fraction = 0.01; ///< tolerated fraction of differing pixels [0..1]
};

struct CompareResult {
  bool size_match = false;
  int width_a = 0, height_a = 0;   ///< [px]
  int width_b = 0, height_b = 0;   ///< [px]
  int max_diff = 0;                ///< largest per-pixel difference [0..255]
  double mean_diff = 0.0;          ///< mean per-pixel difference [0..255]
  long differing_pixels = 0;       ///< pixels with difference > tol
  double differing_fraction = 0.0; ///< differing_pixels / pixel count (1 on a size mismatch)
  bool match = false;
  CompareOptions options;          ///< the thresholds that were applied

  /// One-line JSON object: width, height, max_diff, mean_diff, differing_fraction, tol,
  /// max_fraction, match, and on a size mismatch size_mismatch plus both sizes.
  std::string json() const;
};

/// Compare a against b. Never throws for a size mismatch: that is a non-match with
/// size_match = false. Throws Error for invalid options (tol outside 0..255, max_fraction
/// outside [0, 1]).
CompareResult compareImages(const Image& a, const Image& b, const CompareOptions& options = {});

/// Amplified difference image (opaque RGB): per channel min(255, gain * max(|a_c - b_c|,
/// |a_alpha - b_alpha|)). Throws Error when the sizes differ.
Image diffImage(const Image& a, const Image& b, int gain = 4);

}  // namespace terracut
