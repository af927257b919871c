// The one error type of terracut. Library code throws it with context (file, key path,
// value); the command prints what() and exits non-zero. Never used for programming errors.
#pragma once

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

}  // namespace terracut
