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

/// Whether `path` lies strictly inside `folder`, both made absolute and resolved as far as
/// they exist (std::filesystem::weakly_canonical: links and ".." followed): an input that an
/// output folder's replacement would delete (`terracut run`'s --out, a batch's run folders).
/// False when either cannot be resolved, or `path` is empty.
bool liesInside(const std::filesystem::path& folder, const std::filesystem::path& path);

}  // namespace terracut
