#include "core/file_read.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "core/error.h"

namespace terracut {

namespace fs = std::filesystem;

std::string readRegularFile(const fs::path& path, std::uintmax_t max_bytes, const std::string& what) {
  const std::string name = what + " " + path.string();
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::is_directory(st)) throw Error(name + " is a folder, not a file");
  if (fs::exists(st) && !fs::is_regular_file(st))
    throw Error(name + " is not a regular file (a device, pipe or socket)");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw Error("cannot open " + name + (err ? std::string(": ") + std::strerror(err) : std::string()));
  }
  std::string text;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    text.append(buf, size_t(in.gcount()));
    if (text.size() > max_bytes)
      throw Error(name + " is larger than " + std::to_string(max_bytes) + " bytes, the limit of a " + what);
  }
  if (in.bad()) throw Error("cannot read " + name);
  return text;
}

bool liesInside(const fs::path& folder, const fs::path& path) {
  // Only the non-throwing overloads: fs::absolute("") throws.
  if (folder.empty() || path.empty()) return false;
  auto resolved = [](const fs::path& p, fs::path& out) {
    std::error_code ec;
    const fs::path a = fs::absolute(p, ec);
    if (ec) return false;  // checked before weakly_canonical, which would clear ec
    out = fs::weakly_canonical(a, ec);
    return !ec;
  };
  fs::path d, q;
  if (!resolved(folder, d) || !resolved(path, q)) return false;
  const auto [a, b] = std::mismatch(d.begin(), d.end(), q.begin(), q.end());
  return a == d.end() && b != q.end();  // d is a proper prefix of q
}

}  // namespace terracut
