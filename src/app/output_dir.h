// Output folder of `terracut run` (docs/hostile_input.md, "The output folder"). Everything is
// written into a staging folder `.NAME.partial-PID` beside DIR, and the staged folder
// replaces DIR in one rename when the run succeeded, so DIR holds either the old outputs or
// the new ones, never a mix and never half-written files:
//   - DIR is checked before the first step: it must not be a file or a mount point (which
//     rename(2) cannot replace); an existing non-empty
//     folder is replaced whole only if a previous `terracut run` wrote it (it holds the
//     marker file `.terracut-run`) or `--overwrite` is given, otherwise the run is refused;
//     the parent folder must be writable (the staging folder is created there at once).
//   - The replacement is one renameat2(RENAME_EXCHANGE) when DIR exists (one rename(2)
//     when it does not); the old content is then deleted. No stale frames/ survive a rerun.
//   - A symbolic link DIR to a folder stands for its target: the target is checked and
//     replaced as above, the staging folder is made beside the target (on its file system),
//     and the link is kept. A link to nothing is refused.
//   - For a NAME near the 255 bytes of a file name the staging stem is NAME's first bytes and
//     a hash of it (`.PREFIX~HASH.partial-PID`); a NAME over 255 bytes is refused.
//   - A failed or interrupted (SIGINT/SIGTERM) run removes its staging folder and leaves
//     DIR untouched; a killed one (SIGKILL, power loss) leaves only `.NAME.partial-PID`,
//     which the next run into DIR removes when process PID is gone.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "core/file_write.h"

namespace terracut::app {

class OutputDir {
 public:
  /// Check `dir` and create the staging folder; throws terracut::Error naming `dir` when it
  /// is empty, a file, a foreign non-empty folder without `overwrite`, or its folder is not
  /// writable; OutputError (a runtime failure) when the staging folder cannot be made in a
  /// folder that passed those checks (a full disk, a quota).
  OutputDir(const std::filesystem::path& dir, bool overwrite);
  ~OutputDir();  ///< removes the staging folder unless commit() ran
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  const std::filesystem::path& staging() const { return staging_; }
  /// Write a JSON document into the staging folder (indent < 0: compact). Throws
  /// terracut::Error naming the file and the JSON path of the first non-finite number:
  /// every number written is finite (no `null` where a number belongs); OutputError when the
  /// file cannot be written.
  void writeJson(const std::string& name, const nlohmann::json& doc, int indent = 1) const;
  /// Make the staged folder DIR (see above); throws OutputError when a rename fails or DIR
  /// became a file during the run.
  void commit();

  /// Name of the marker file a run leaves in its output folder.
  static constexpr const char* kMarker = ".terracut-run";

 private:
  std::filesystem::path dir_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

/// JSON path of the first number in `doc` that is not finite ("" when all are).
std::string firstNonFinite(const nlohmann::json& doc);

/// Write bytes to path atomically (temporary name in the same folder, then rename); throws
/// OutputError with the OS's reason (core/file_write.h).
using ::terracut::writeFileAtomic;

/// Remove `.NAME.partial-PID` (and `.NAME.old-PID`) folders beside `dir` whose process is
/// gone; returns how many were removed.
int removeStaleStaging(const std::filesystem::path& dir);

}  // namespace terracut::app
