// terracut compare A.png B.png [--tol T] [--max-fraction F] [--diff OUT.png]
// terracut compare A_DIR B_DIR [--tol T] [--max-fraction F] [--diff OUT_DIR]
//
// Two folders compare a frame sequence (docs/outputs.md, "terracut compare"): the PNGs of
// each (of its frames/ subfolder when it has one: a run's output folder), paired by file name,
// each pair judged as two images are; one JSON line for the whole sequence; exit 0 when every
// pair matches and both folders hold the same names.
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

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/cli_support.h"
#include "app/commands.h"
#include "core/error.h"
#include "core/file_write.h"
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
  // The image is written whole and renamed over the path (writeFileAtomic): that replaced a
  // device, a pipe or a symbolic link with a regular file (`--diff /dev/null` as root).
  const fs::file_status link = fs::symlink_status(diff, ec);
  if (fs::is_symlink(link))
    throw Error("--diff " + diff + " is a symbolic link: the difference image would replace the link, not write " +
                "its target; give the target's path, or a new file");
  if (fs::exists(link) && !fs::is_regular_file(link) && !fs::is_directory(link))
    throw Error("--diff " + diff + " is not a regular file (a device, pipe or socket): the difference image would " +
                "replace it; give a PNG file path");
  const fs::path abs = fs::absolute(diff, ec);
  const fs::path folder = ec ? fs::path() : abs.parent_path();
  if (folder.empty() || !fs::is_directory(folder, ec))
    throw Error("--diff " + diff + ": the folder " + folder.string() + " does not exist; create it, or give another path");
  if (::access(folder.c_str(), W_OK | X_OK) != 0)
    throw Error("--diff " + diff + ": the folder " + folder.string() + " is not writable; give another path");
}

namespace fs = std::filesystem;

/// The marker a sequence compare leaves in its --diff folder: a folder holding it may be
/// written again (its PNGs are replaced), any other non-empty folder is refused.
constexpr const char* kDiffMarker = ".terracut-compare";

/// The folder of a sequence whose PNGs are compared: DIR/frames when DIR has one (a run's
/// output folder, docs/outputs.md), else DIR.
fs::path frameFolder(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir / "frames", ec) ? dir / "frames" : dir;
}

/// The regular files named *.png (or *.PNG) directly in `folder`, by name.
std::map<std::string, fs::path> pngFiles(const fs::path& folder) {
  std::map<std::string, fs::path> files;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() < 5) continue;
    std::string ext = name.substr(name.size() - 4);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    std::error_code e;
    if (ext == ".png" && fs::is_regular_file(it->path(), e)) files[name] = it->path();
  }
  if (ec) throw Error("cannot list " + folder.string() + ": " + ec.message());
  return files;
}

/// --diff with two folders: a folder to write the difference images into, new (its parent must
/// exist), empty, or an earlier sequence compare's (kDiffMarker); never one of the compared
/// folders. Made, marked and emptied of its PNGs here (the images are read after this check).
fs::path prepareDiffFolder(const std::string& diff, const std::vector<fs::path>& compared) {
  if (diff.empty()) throw Error("--diff: empty path; give the folder to write the difference images into");
  std::error_code ec;
  const fs::path out = fs::absolute(diff, ec);
  const fs::file_status st = fs::status(out, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    throw Error("--diff " + diff + " is a file; with two folders --diff names a folder for the difference images");
  for (const fs::path& c : compared) {
    std::error_code e;
    if (fs::exists(st) && fs::equivalent(out, c, e))
      throw Error("--diff " + diff + " is a folder being compared (" + c.string() +
                  "): the difference images would join its frames; give another folder");
  }
  if (!fs::exists(st)) {
    if (!fs::is_directory(out.parent_path(), ec))
      throw Error("--diff " + diff + ": the folder " + out.parent_path().string() + " does not exist; create it, or give another path");
    if (!fs::create_directory(out, ec) || ec)
      throw Error("--diff " + diff + ": cannot create the folder (" + ec.message() + ")");
  } else if (!fs::exists(out / kDiffMarker)) {
    if (!fs::is_empty(out, ec))
      throw Error("--diff " + diff + " is a folder that holds other files and was not written by terracut compare; "
                  "give a new or empty folder");
  }
  if (::access(out.c_str(), W_OK | X_OK) != 0)
    throw Error("--diff " + diff + ": the folder is not writable; give another path");
  // An earlier compare's difference images go first: a stale one would read as a mismatch now.
  for (const auto& [name, path] : pngFiles(out)) {
    std::error_code e;
    fs::remove(path, e);
  }
  writeFileAtomic(out / kDiffMarker, "written by terracut compare A_DIR B_DIR --diff: its PNGs are replaced by the next\n");
  return out;
}

std::string nameList(const std::vector<std::string>& names, size_t most = 8) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < most; ++i) s += (i ? ", " : "") + names[i];
  if (names.size() > most) s += ", ... (" + std::to_string(names.size() - most) + " more)";
  return s;
}

int runCompareFolders(const CompareArgs& a) {
  const fs::path dir_a = a.files[0], dir_b = a.files[1];
  const fs::path fa = frameFolder(dir_a), fb = frameFolder(dir_b);
  const std::map<std::string, fs::path> pa = pngFiles(fa), pb = pngFiles(fb);
  if (pa.empty() && pb.empty())
    throw Error("no PNG file in " + fa.string() + " or " + fb.string() + ": nothing to compare");
  fs::path diff_dir;
  if (a.diff_given) diff_dir = prepareDiffFolder(a.diff_path, {dir_a, dir_b, fa, fb});
  CompareOptions opt;
  opt.tol = static_cast<int>(a.tol);
  opt.max_fraction = a.max_fraction;
  std::vector<std::string> only_a, only_b, mismatching;
  nlohmann::ordered_json bad = nlohmann::ordered_json::array();
  int compared = 0, matching = 0, worst = 0, diffs = 0;
  std::string worst_name, write_error;
  double worst_fraction = 0.0;
  for (const auto& [name, path] : pa)
    if (!pb.count(name)) only_a.push_back(name);
  for (const auto& [name, path] : pb)
    if (!pa.count(name)) only_b.push_back(name);
  for (const auto& [name, path] : pa) {
    const auto other = pb.find(name);
    if (other == pb.end()) continue;
    const Image img_a = readPng(path.string());
    const Image img_b = readPng(other->second.string());
    const CompareResult r = compareImages(img_a, img_b, opt);
    ++compared;
    if (r.match) {
      ++matching;
    } else {
      mismatching.push_back(name);
      nlohmann::ordered_json j = {{"name", name}, {"max_diff", r.max_diff}, {"differing_fraction", r.differing_fraction}};
      if (!r.size_match) {
        j["size_mismatch"] = true;
        j["size_a"] = {r.width_a, r.height_a};
        j["size_b"] = {r.width_b, r.height_b};
      }
      bad.push_back(j);
      if (!diff_dir.empty() && r.size_match && write_error.empty()) {
        try {
          writePng((diff_dir / name).string(), diffImage(img_a, img_b));
          ++diffs;
        } catch (const OutputError& e) {
          // The comparison goes on and its JSON line is printed; then exit 1 (a full disk).
          write_error = "--diff: " + std::string(e.what());
        }
      }
    }
    if (r.size_match && (r.max_diff > worst || worst_name.empty())) {
      worst = r.max_diff;
      worst_name = name;
    }
    worst_fraction = std::max(worst_fraction, r.differing_fraction);
  }
  const bool match = mismatching.empty() && only_a.empty() && only_b.empty();
  nlohmann::ordered_json j;
  j["folder_a"] = fa.string();
  j["folder_b"] = fb.string();
  j["frames_a"] = pa.size();
  j["frames_b"] = pb.size();
  j["compared"] = compared;
  j["matching"] = matching;
  j["max_diff"] = worst;
  j["max_diff_frame"] = worst_name;
  j["differing_fraction_max"] = worst_fraction;
  j["tol"] = opt.tol;
  j["max_fraction"] = opt.max_fraction;
  j["mismatching"] = bad;
  j["only_in_a"] = only_a;
  j["only_in_b"] = only_b;
  j["match"] = match;
  writeStdout(j.dump() + "\n");
  std::string line = "terracut compare: " + std::to_string(matching) + " of " + std::to_string(compared) +
                     " frame pairs match (tol " + std::to_string(opt.tol) + ", max fraction " +
                     nlohmann::json(opt.max_fraction).dump() + ")";
  if (!mismatching.empty()) line += "; differ: " + nameList(mismatching);
  if (!only_a.empty()) line += "; only in " + fa.string() + ": " + nameList(only_a);
  if (!only_b.empty()) line += "; only in " + fb.string() + ": " + nameList(only_b);
  if (!diff_dir.empty()) line += "; " + std::to_string(diffs) + " difference images in " + diff_dir.string();
  std::fprintf(stderr, "%s\n", line.c_str());
  if (!write_error.empty()) throw OutputError(write_error + " (no further difference image written)");  // exit 1
  return match ? 0 : 1;
}

int runCompare(const CompareArgs& a) {
  {
    // Two folders: a frame sequence; a folder and a file: bad usage.
    std::error_code ea, eb;
    const bool da = fs::is_directory(a.files[0], ea), db = fs::is_directory(a.files[1], eb);
    if (da && db) return runCompareFolders(a);
    if (da != db)
      throw Error("cannot compare a folder with a file: '" + a.files[da ? 0 : 1] +
                  "' is a folder; give two PNG files, or two folders of frames");
  }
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
      "images match when the fraction of differing pixels <= F. Two folders compare their PNGs (those of their "
      "frames/ when they have one: run folders) pair by pair by name; they match when every pair matches and "
      "the names are the same. Prints one JSON line.");
  cmd->add_option("images", args->files, "the two images A.png B.png, or two folders of frames")->required()->expected(2);
  addNumber(*cmd, "--tol", args->tol, "per-pixel tolerance T (largest channel difference, of 255)",
            NumberRange{0.0, 255.0, false, false, true});
  addNumber(*cmd, "--max-fraction", args->max_fraction, "largest fraction F of differing pixels", NumberRange{0.0, 1.0});
  cmd->add_option("--diff", args->diff_path,
                  "write |A - B| x 4 per channel as a PNG (atomically); not A or B, checked before reading; with two "
                  "folders, a folder (new, empty or an earlier compare's) for the differing pairs' images")
      ->type_name("OUT.png|OUT_DIR")
      ->each([args](const std::string&) { args->diff_given = true; });
  cmd->footer("Exit 0 match, 1 mismatch (a size mismatch, or a frame in one folder only, included) or a runtime failure (the --diff image could "
              "not be written; the message says why), 2 bad input.");
  cmd->callback([args, &exit_code] { runCommand("compare", exit_code, [&] { return runCompare(*args); }); });
}

}  // namespace terracut::app
