#include "render/reference_check.h"

#include <cstdlib>
#include <filesystem>
#include <string_view>

namespace terracut {

namespace fs = std::filesystem;

bool updateReferencesRequested() {
  const char* v = std::getenv("TERRACUT_UPDATE_REFERENCES");
  return v && *v && std::string_view(v) != "0";
}

ReferenceCheck checkReference(const std::string& name, const Image& candidate,
                              const std::string& reference_dir, const std::string& failure_dir,
                              const CompareOptions& options, const std::string& update_command) {
  ReferenceCheck out;
  const std::string ref_path = (fs::path(reference_dir) / (name + ".png")).string();
  if (updateReferencesRequested()) {
    fs::create_directories(reference_dir);
    writePng(ref_path, candidate);
    out.passed = out.updated = true;
    out.message = "reference '" + ref_path + "' written (TERRACUT_UPDATE_REFERENCES is set)";
    return out;
  }

  out.missing = !fs::exists(ref_path);
  Image reference;
  if (!out.missing) {
    reference = readPng(ref_path);
    out.result = compareImages(candidate, reference, options);
    if (out.result.match) {
      out.passed = true;
      out.message = name + ": match " + out.result.json();
      return out;
    }
  }

  fs::create_directories(failure_dir);
  out.candidate_path = fs::absolute(fs::path(failure_dir) / (name + ".candidate.png")).string();
  writePng(out.candidate_path, candidate);
  std::string msg;
  if (out.missing) {
    msg = name + ": reference '" + ref_path + "' is missing.\n";
  } else {
    msg = name + ": image differs from '" + ref_path + "': " + out.result.json() + "\n";
    if (out.result.size_match) {
      out.diff_path = fs::absolute(fs::path(failure_dir) / (name + ".diff.png")).string();
      writePng(out.diff_path, diffImage(candidate, reference));
      msg += "  diff (|a-b| x 4): " + out.diff_path + "\n";
    } else {
      msg += "  sizes differ: candidate " + std::to_string(candidate.width) + "x" +
             std::to_string(candidate.height) + ", reference " +
             std::to_string(reference.width) + "x" + std::to_string(reference.height) + "\n";
    }
  }
  msg += "  candidate: " + out.candidate_path + "\n";
  msg += "  if the new image is right, regenerate the references with:\n    " + update_command;
  out.message = msg;
  return out;
}

}  // namespace terracut
