#include "app/output_dir.h"

#include <fstream>
#include <system_error>
#include <unistd.h>

#include "core/error.h"

namespace fs = std::filesystem;

namespace terracut::app {

void writeFileAtomic(const fs::path& path, const std::string& bytes) {
  const fs::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error("cannot write " + tmp.string());
    out.write(bytes.data(), std::streamsize(bytes.size()));
    if (!out) throw Error("write failed: " + tmp.string());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp);
    throw Error("cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
  }
}

OutputDir::OutputDir(const fs::path& dir) : dir_(dir) {
  std::error_code ec;
  const fs::path parent = fs::absolute(dir).parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw Error("cannot create " + parent.string() + ": " + ec.message());
  staging_ = parent / ("." + fs::absolute(dir).filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(staging_, ec);
  fs::create_directories(staging_, ec);
  if (ec) throw Error("cannot create " + staging_.string() + ": " + ec.message());
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void OutputDir::writeJson(const std::string& name, const nlohmann::json& doc, int indent) const {
  writeFileAtomic(staging_ / name, doc.dump(indent) + "\n");
}

void OutputDir::commit() {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw Error("cannot create " + dir_.string() + ": " + ec.message());
  for (const auto& entry : fs::directory_iterator(staging_)) {
    const fs::path target = dir_ / entry.path().filename();
    if (entry.is_directory()) fs::remove_all(target, ec);
    fs::rename(entry.path(), target, ec);
    if (ec) throw Error("cannot move " + entry.path().string() + " to " + target.string() + ": " + ec.message());
  }
  fs::remove_all(staging_, ec);
  committed_ = true;
}

}  // namespace terracut::app
