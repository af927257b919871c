// Streaming writer of forces.json (docs/outputs.md): the meta block first, then one step
// record at a time, so that a run's memory does not grow with its step count. The bytes are
// those of nlohmann::json::dump(1) of {"meta": ..., "steps": [...]} plus a newline (the
// document forcesJson() builds in memory), which tests/sim/test_step_log.cpp checks.
#pragma once

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

namespace terracut {

class StepLogWriter {
 public:
  /// Opens `path` (replacing it) and writes the meta block. Throws OutputError (core/error.h:
  /// a runtime failure, with the OS's reason) when it cannot.
  StepLogWriter(const std::filesystem::path& path, const nlohmann::json& meta);
  /// Appends one element of "steps"; throws OutputError as soon as a write fails (the stream
  /// writes when its buffer fills).
  void append(const nlohmann::json& record);
  /// Closes the array and the document, flushes and closes the file; throws OutputError when
  /// that fails.
  void finish();

 private:
  void check(const char* when);  ///< throws OutputError when the stream failed

  std::filesystem::path path_;
  std::ofstream out_;
  size_t count_ = 0;
};

}  // namespace terracut
