// Image regression against stored reference PNGs (STYLE.md "Image regression").
//
// checkReference() compares a freshly rendered candidate with <reference_dir>/<name>.png.
// On a mismatch, or when the reference is missing, it writes <name>.candidate.png and (when
// the sizes agree) <name>.diff.png into `failure_dir` and returns a message naming both
// files and the one command that regenerates the references. References are rewritten
// only on request: with the environment variable TERRACUT_UPDATE_REFERENCES=1 the
// candidate replaces the reference and the check passes.
#pragma once

#include <string>

#include "render/image.h"
#include "render/image_compare.h"

namespace terracut {

struct ReferenceCheck {
  bool passed = false;
  bool updated = false;        ///< the reference was (re)written (TERRACUT_UPDATE_REFERENCES=1)
  bool missing = false;        ///< no reference existed
  CompareResult result;        ///< valid when the reference existed
  std::string candidate_path;  ///< written on failure
  std::string diff_path;       ///< written on failure when the sizes agree
  std::string message;         ///< human-readable verdict, with paths and the update command
};

/// True when TERRACUT_UPDATE_REFERENCES is set to a non-empty value other than "0".
bool updateReferencesRequested();

/// `update_command` is printed in failure messages, e.g.
/// "TERRACUT_UPDATE_REFERENCES=1 ctest --test-dir build -R 'render regression'".
ReferenceCheck checkReference(const std::string& name, const Image& candidate,
                              const std::string& reference_dir, const std::string& failure_dir,
                              const CompareOptions& options, const std::string& update_command);

}  // namespace terracut
