// Reading an input file whole, bounded: a device (/dev/zero), a pipe (a FIFO blocks its
// reader until a writer comes) or a mistaken huge file is refused before or while it is read,
// instead of growing memory until std::bad_alloc or waiting forever.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace terracut {

/// The bytes of the regular file `path` (a symbolic link is followed). Throws Error naming
/// `what` and `path`: a folder ("is a folder, not a file"), anything else that is not a
/// regular file ("is not a regular file (a device, pipe or socket)"), a file that cannot be
/// opened (with the OS's reason), and a file longer than `max_bytes`.
std::string readRegularFile(const std::filesystem::path& path, std::uintmax_t max_bytes, const std::string& what);

}  // namespace terracut
