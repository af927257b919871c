// Output staging for `terracut run`: everything is written into a hidden staging folder
// beside DIR and moved into DIR only when the run succeeded, so a failed or interrupted run
// never leaves half-written outputs (SPEC section 9).
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace terracut::app {

class OutputDir {
 public:
  explicit OutputDir(const std::filesystem::path& dir);
  ~OutputDir();  ///< removes the staging folder unless commit() ran
  const std::filesystem::path& staging() const { return staging_; }
  /// Write a JSON document into the staging folder (indent < 0: compact).
  void writeJson(const std::string& name, const nlohmann::json& doc, int indent = 1) const;
  /// Move every staged file into the final folder (replacing files of the same name; an
  /// old frames/ folder is replaced whole so that no stale frames remain).
  void commit();

 private:
  std::filesystem::path dir_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

/// Write bytes to path atomically (temporary name in the same folder, then rename).
void writeFileAtomic(const std::filesystem::path& path, const std::string& bytes);

}  // namespace terracut::app
