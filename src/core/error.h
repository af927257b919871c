// The error types of terracut. Library code throws Error for bad input with context (file,
// key path, value), OutputError when the file system fails to take an output; the command
// prints what() and exits 2 or 1 (app/cli_support.h, runCommand). Never used for programming
// errors.
#pragma once

#include <cstring>
#include <stdexcept>
#include <string>

namespace terracut {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// A bad scene file or override: names the key path (e.g. "soil.phi_deg") and the value.
class SceneError : public Error {
 public:
  SceneError(const std::string& key_path, const std::string& message)
      : Error(key_path.empty() ? message : key_path + ": " + message), key_path_(key_path) {}
  const std::string& keyPath() const { return key_path_; }

 private:
  std::string key_path_;
};

/// Writing an output failed at run time (create, write, flush or rename: a full disk, a quota,
/// a file size limit, an I/O error): a runtime failure, exit 1, not bad input. The message
/// names the file and ends in the OS's reason (osReason). Deliberately not an Error: a command
/// maps Error to exit 2. Paths refused before anything is written (an --out that is a file, a
/// folder that is not writable) are Errors.
class OutputError : public std::runtime_error {
 public:
  explicit OutputError(const std::string& what) : std::runtime_error(what) {}
};

/// strerror(err), e.g. "No space left on device"; for 0 (a stream that failed without
/// setting errno) "the system gave no reason".
inline std::string osReason(int err) { return err != 0 ? std::strerror(err) : "the system gave no reason"; }

}  // namespace terracut
