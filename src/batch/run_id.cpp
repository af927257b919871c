#include "batch/run_id.h"

#include <cstdio>
#include <fstream>
#include <vector>

#include "core/error.h"

namespace terracut::batch {

std::uint64_t fnv1a64(const std::string& bytes, std::uint64_t seed) {
  std::uint64_t h = seed;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

std::string hex64(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string runId(const nlohmann::json& overrides, int repeat, int repeats) {
  // nlohmann::json objects are std::map-ordered, so dump() is already key-sorted.
  std::string id = "r" + hex64(fnv1a64(overrides.dump())).substr(0, 12);
  if (repeats > 1) id += "-" + std::to_string(repeat);
  return id;
}

std::string fileHash(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path.string() + " to hash it");
  std::uint64_t h = kHashBasis;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      h ^= static_cast<unsigned char>(buf[size_t(i)]);
      h *= 1099511628211ULL;
    }
  }
  return hex64(h);
}

std::filesystem::path selfExe() {
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot resolve /proc/self/exe: " + ec.message());
  return p;
}

}  // namespace terracut::batch
