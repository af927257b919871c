// terracut compare A.png B.png [--tol T] [--max-fraction F] [--diff OUT.png]
//
// Prints one JSON line (render/image_compare.h: width, height, max_diff, mean_diff,
// differing_fraction, tol, max_fraction, match). Exit codes:
//   0  the images match: same size and at most F of the pixels differ by more than T
//   1  they do not match; a size mismatch is a mismatch too (JSON with "size_mismatch",
//      a message on stderr naming both sizes, no diff image)
//   2  bad input: unreadable or missing file, unknown flag, bad number, a --diff path refused
//      (message on stderr)
//   1  also when the --diff image cannot be written (a full disk: the OS's reason on stderr)
// Defaults: T = 8 (of 255, per pixel, largest channel difference over R, G, B and alpha; an
// image without alpha is opaque, 255), F = 0.01.
// --diff writes |A - B| x 4 per channel (clamped) as a PNG, atomically. It is checked before
// the images are read (exit 2): it must not be A or B (the same file, also through a symbolic
// link or ".."), nor a folder, and its folder must exist and be writable.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "app/cli_support.h"
#include "app/commands.h"
#include "core/error.h"
#include "render/image.h"
#include "render/image_compare.h"

namespace terracut::app {

namespace {

struct CompareArgs {
  std::vector<std::string> files;
  double tol = 8.0;
  double max_fraction = 0.01;
  std::string diff_path;
  bool diff_given = false;  ///< --diff on the command line (an empty path is an error, not "no diff")
};

/// Refuse a --diff path that cannot be written or whose writing would replace an input: the
/// diff went over A with `--diff A.png`, and the comparison's later runs compared the diff.
void checkDiffPath(const std::string& diff, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  if (diff.empty()) throw Error("--diff: empty path; give the PNG file to write the difference image into");
  std::error_code ec;
  const fs::file_status st = fs::status(diff, ec);
  if (fs::exists(st)) {
    for (size_t i = 0; i < inputs.size(); ++i) {
      std::error_code e;
      if (fs::equivalent(diff, inputs[i], e))
        throw Error("--diff " + diff + " is the same file as the " + (i == 0 ? "first" : "second") + " image, " +
                    inputs[i] + ": the difference image would replace it; give another --diff path");
    }
    if (fs::is_directory(st))
      throw Error("--diff " + diff + " is a folder, not a file; give a file path such as " +
                  (fs::path(diff) / "diff.png").string());
  }
  const fs::path abs = fs::absolute(diff, ec);
  const fs::path folder = ec ? fs::path() : abs.parent_path();
  if (folder.empty() || !fs::is_directory(folder, ec))
    throw Error("--diff " + diff + ": the folder " + folder.string() + " does not exist; create it, or give another path");
  if (::access(folder.c_str(), W_OK | X_OK) != 0)
    throw Error("--diff " + diff + ": the folder " + folder.string() + " is not writable; give another path");
}

int runCompare(const CompareArgs& a) {
  if (a.diff_given) checkDiffPath(a.diff_path, a.files);
  CompareOptions opt;
  opt.tol = static_cast<int>(a.tol);
  opt.max_fraction = a.max_fraction;
  const Image img_a = readPng(a.files[0]);
  const Image img_b = readPng(a.files[1]);
  const CompareResult r = compareImages(img_a, img_b, opt);
  writeStdout(r.json() + "\n");
  if (!r.size_match) {
    std::fprintf(stderr, "terracut compare: sizes differ: %s is %dx%d, %s is %dx%d%s\n", a.files[0].c_str(),
                 img_a.width, img_a.height, a.files[1].c_str(), img_b.width, img_b.height,
                 a.diff_path.empty() ? "" : " (no diff image written)");
    return 1;
  }
  if (!a.diff_path.empty()) {
    try {
      writePng(a.diff_path, diffImage(img_a, img_b));
    } catch (const OutputError& e) {
      throw OutputError("--diff: " + std::string(e.what()));  // exit 1, after the JSON line
    }
  }
  return r.match ? 0 : 1;
}

}  // namespace

void addCompareCommand(CLI::App& root, int& exit_code) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd = root.add_subcommand(
      "compare",
      "Compare two PNG images: a pixel differs when max over R,G,B,A of |a-b| > T (A = 255 without alpha); the "
      "images match when the "
      "fraction of differing pixels <= F. Prints one JSON line.");
  cmd->add_option("images", args->files, "the two images A.png B.png")->required()->expected(2);
  addNumber(*cmd, "--tol", args->tol, "per-pixel tolerance T (largest channel difference, of 255)",
            NumberRange{0.0, 255.0, false, false, true});
  addNumber(*cmd, "--max-fraction", args->max_fraction, "largest fraction F of differing pixels", NumberRange{0.0, 1.0});
  cmd->add_option("--diff", args->diff_path,
                  "write |A - B| x 4 per channel as a PNG (atomically); not A or B, checked before reading")
      ->type_name("OUT.png")
      ->each([args](const std::string&) { args->diff_given = true; });
  cmd->footer("Exit 0 match, 1 mismatch (a size mismatch included) or a runtime failure (the --diff image could "
              "not be written; the message says why), 2 bad input.");
  cmd->callback([args, &exit_code] { runCommand("compare", exit_code, [&] { return runCompare(*args); }); });
}

}  // namespace terracut::app
