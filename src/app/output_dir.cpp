#include "app/output_dir.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <system_error>
#include <unistd.h>
#include <vector>

#include "core/error.h"

namespace fs = std::filesystem;

namespace terracut::app {

namespace {

// renameat2(RENAME_EXCHANGE) through syscall(): glibc 2.28+ has a wrapper, but older
// headers do not declare it. Returns false (errno set) when the kernel or file system
// cannot exchange.
bool exchangePaths(const fs::path& a, const fs::path& b) {
#ifdef SYS_renameat2
  constexpr unsigned kRenameExchange = 1u << 1;  // RENAME_EXCHANGE
  return ::syscall(SYS_renameat2, AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), kRenameExchange) == 0;
#else
  errno = ENOSYS;
  return false;
#endif
}

// Whether folder `dir` is the root of a mount (a container's volume, a disk, a tmpfs, "/"),
// which rename(2) cannot move or replace (EBUSY): statx's STATX_ATTR_MOUNT_ROOT (Linux 5.8),
// else a device other than its parent's (a bind mount within one file system then passes).
bool isMountPoint(const fs::path& dir) {
#ifdef STATX_ATTR_MOUNT_ROOT
  struct statx sx {};
  if (::statx(AT_FDCWD, dir.c_str(), AT_NO_AUTOMOUNT, STATX_BASIC_STATS, &sx) == 0 &&
      (sx.stx_attributes_mask & STATX_ATTR_MOUNT_ROOT) != 0)
    return (sx.stx_attributes & STATX_ATTR_MOUNT_ROOT) != 0;
#endif
  struct stat a {}, b {};
  return ::stat(dir.c_str(), &a) == 0 && ::stat(dir.parent_path().c_str(), &b) == 0 &&
         (a.st_dev != b.st_dev || a.st_ino == b.st_ino);
}

/// The longest file name the file systems we meet take (NAME_MAX of ext4, XFS, tmpfs, NFS).
constexpr std::size_t kNameMax = 255;

/// ".NAME" of the staging folders beside DIR (".NAME.partial-PID", ".NAME.old-PID"). For a
/// NAME within about 30 bytes of kNameMax (85 CJK characters are 255 bytes) these were too
/// long, and a valid --out failed with "File name too long" (exit 1): the stem is then NAME's
/// first bytes and 16 hex digits of its FNV-1a hash, still one stem per NAME.
std::string stagingStem(const std::string& name) {
  constexpr std::size_t kSuffix = 9 + 10;  // ".partial-" (the longer of the two) and a pid
  if (1 + name.size() + kSuffix <= kNameMax) return "." + name;
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a 64 (the standard basis; no ids depend on it)
  for (const unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return "." + name.substr(0, kNameMax - 1 - kSuffix - 17) + "~" + hex;
}

bool processAlive(long pid) { return pid > 0 && (::kill(pid_t(pid), 0) == 0 || errno == EPERM); }

}  // namespace

std::string firstNonFinite(const nlohmann::json& doc) {
  // Iterative: the documents are shallow, but this also guards what we write.
  std::vector<std::pair<const nlohmann::json*, std::string>> todo = {{&doc, ""}};
  while (!todo.empty()) {
    const auto [node, path] = todo.back();
    todo.pop_back();
    if (node->is_number_float()) {
      if (!std::isfinite(node->get<double>())) return path.empty() ? "(document)" : path;
    } else if (node->is_object()) {
      for (auto it = node->rbegin(); it != node->rend(); ++it)
        todo.push_back({&it.value(), path.empty() ? it.key() : path + "." + it.key()});
    } else if (node->is_array()) {
      for (size_t i = node->size(); i-- > 0;) todo.push_back({&(*node)[i], path + "[" + std::to_string(i) + "]"});
    }
  }
  return "";
}

int removeStaleStaging(const fs::path& dir) {
  const fs::path abs = fs::absolute(dir).lexically_normal();
  const fs::path parent = abs.parent_path();
  const std::string name = abs.filename().string();
  int removed = 0;
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) return 0;
  for (const auto& entry : fs::directory_iterator(parent, ec)) {
    const std::string f = entry.path().filename().string();
    for (const std::string& prefix : {stagingStem(name) + ".partial-", stagingStem(name) + ".old-"}) {
      if (f.rfind(prefix, 0) != 0) continue;
      const std::string pid_text = f.substr(prefix.size());
      if (pid_text.empty() || pid_text.size() > 10 || pid_text.find_first_not_of("0123456789") != std::string::npos)
        continue;
      if (processAlive(std::stol(pid_text))) continue;
      std::error_code rm;
      fs::remove_all(entry.path(), rm);
      if (!rm) ++removed;
    }
  }
  return removed;
}

OutputDir::OutputDir(const fs::path& dir, bool overwrite) {
  if (dir.empty()) throw Error("--out: empty path; give the folder to write the outputs into");
  dir_ = fs::absolute(dir).lexically_normal();
  if (dir_.filename().empty()) dir_ = dir_.parent_path();  // "out/" -> "out"
  if (dir_.filename().string().size() > kNameMax) {
    throw Error("--out " + dir.string() + ": the folder's name is " + std::to_string(dir_.filename().string().size()) +
                " bytes long, more than the " + std::to_string(kNameMax) + " a file system takes; give a shorter name");
  }
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(dir_, ec))) {
    // A link to a folder (a cluster's scratch disk linked into a project, say): the outputs
    // go to its target, which is then replaced as DIR itself would be, and the link stays.
    // Replacing DIR itself exchanged the link for a real folder beside it: the outputs landed
    // on the link's file system and the link was gone.
    std::error_code resolve;
    const fs::path target = fs::canonical(dir_, resolve);
    if (resolve) {
      throw Error("--out " + dir.string() + " is a symbolic link to " + fs::read_symlink(dir_, ec).string() +
                  ", which does not exist; create that folder, or give another path");
    }
    dir_ = target;
  }
  const fs::file_status st = fs::symlink_status(dir_, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(fs::status(dir_, ec))) {
      throw Error("--out " + dir.string() + " exists and is not a folder; give a folder path");
    }
    // Checked here, not when the run ends: the run had computed everything, written it to the
    // parent's file system (not the mount's), and then failed, "cannot move the old DIR aside:
    // Device or resource busy".
    if (isMountPoint(dir_)) {
      throw Error("--out " + dir.string() + " is a mount point (the root of a file system: a volume, a disk): the "
                  "run stages its outputs beside the folder and replaces it whole at its end, which a mount point "
                  "does not allow; give a folder inside it, such as " + (dir_ / "run").string());
    }
    const bool empty = fs::is_empty(dir_, ec);
    if (ec) throw Error("--out " + dir.string() + ": cannot read the folder: " + ec.message());
    // Ours: the marker, or (outputs of versions before the marker) forces.json and summary.json.
    const bool ours = fs::is_regular_file(dir_ / kMarker, ec) ||
                      (fs::is_regular_file(dir_ / "forces.json", ec) && fs::is_regular_file(dir_ / "summary.json", ec));
    if (!empty && !ours && !overwrite) {
      throw Error("--out " + dir.string() + " is a non-empty folder that terracut run did not write; its whole "
                  "content would be replaced: give --overwrite to allow that, or choose another folder");
    }
  }
  const fs::path parent = dir_.parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw Error("--out " + dir.string() + ": cannot create " + parent.string() + ": " + ec.message());
  if (::access(parent.c_str(), W_OK | X_OK) != 0) {
    throw Error("--out " + dir.string() + ": the folder " + parent.string() + " is not writable");
  }
  removeStaleStaging(dir_);
  staging_ = parent / (stagingStem(dir_.filename().string()) + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(staging_, ec);
  fs::create_directory(staging_, ec);
  // The folder passed the checks above: this is the file system failing (full, a quota).
  if (ec) throw OutputError("--out " + dir.string() + ": cannot create " + staging_.string() + ": " + ec.message());
  try {
    writeFileAtomic(staging_ / kMarker, "written by terracut run; the folder is replaced whole by the next run\n");
  } catch (...) {
    fs::remove_all(staging_, ec);  // no destructor runs for a constructor that throws
    throw;
  }
}

OutputDir::~OutputDir() {
  if (!committed_ && !staging_.empty()) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void OutputDir::writeJson(const std::string& name, const nlohmann::json& doc, int indent) const {
  const std::string bad = firstNonFinite(doc);
  if (!bad.empty()) {
    throw Error(name + ": " + bad + " is not a finite number (an input made a computed quantity overflow)");
  }
  writeFileAtomic(staging_ / name, doc.dump(indent) + "\n");
}

void OutputDir::commit() {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(dir_, ec);
  if (!fs::exists(st)) {
    fs::rename(staging_, dir_, ec);
    if (ec) throw OutputError("cannot move " + staging_.string() + " to " + dir_.string() + ": " + ec.message());
    committed_ = true;
    return;
  }
  if (!fs::is_directory(fs::status(dir_, ec))) {
    throw OutputError("--out " + dir_.string() + " became a file during the run; the outputs were not moved there");
  }
  if (exchangePaths(staging_, dir_)) {
    committed_ = true;
    fs::remove_all(staging_, ec);  // now the old content
    return;
  }
  // No RENAME_EXCHANGE (old kernel, some file systems): move the old folder aside, then the
  // staged one in; DIR is missing between the two renames but never holds a mix.
  const fs::path old = dir_.parent_path() / (stagingStem(dir_.filename().string()) + ".old-" + std::to_string(::getpid()));
  fs::remove_all(old, ec);
  fs::rename(dir_, old, ec);
  if (ec) throw OutputError("cannot move the old " + dir_.string() + " aside: " + ec.message());
  fs::rename(staging_, dir_, ec);
  if (ec) {
    std::error_code back;
    fs::rename(old, dir_, back);
    throw OutputError("cannot move " + staging_.string() + " to " + dir_.string() + ": " + ec.message());
  }
  committed_ = true;
  fs::remove_all(old, ec);
}

}  // namespace terracut::app
