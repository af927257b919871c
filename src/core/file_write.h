// Writing an output file so that a reader never sees half of it: the bytes go to a temporary
// beside the target, which is then renamed over it. Every failure of the file system (open,
// write, close, rename: a full disk, a quota, RLIMIT_FSIZE) throws OutputError naming the
// file and the OS's reason, and removes the temporary.
#pragma once

#include <filesystem>
#include <string>

namespace terracut {

/// Write `bytes` to `path` atomically (temporary `PATH.tmpPID` in the same folder, then
/// rename(2)). Throws OutputError (core/error.h).
void writeFileAtomic(const std::filesystem::path& path, const std::string& bytes);

}  // namespace terracut
