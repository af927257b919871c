#include "core/file_write.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>

#include "core/error.h"

namespace terracut {

namespace {

/// write(2) all of `bytes` to `fd`; false with errno set on failure (a short write that makes
/// no progress is ENOSPC, as the kernel would report on the next call).
bool writeAll(int fd, const std::string& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (n == 0) {
      errno = ENOSPC;
      return false;
    }
    done += size_t(n);
  }
  return true;
}

}  // namespace

void writeFileAtomic(const std::filesystem::path& path, const std::string& bytes) {
  const std::filesystem::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  auto fail = [&](const std::string& what, int err) {
    ::unlink(tmp.c_str());
    throw OutputError(what + ": " + osReason(err));
  };
  // POSIX calls rather than a stream: each step's errno is the reason, and close() is checked
  // (a network file system may report a full disk only there).
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) {
    const int err = errno;
    throw OutputError("cannot create " + tmp.string() + " (the temporary of " + path.string() + "): " + osReason(err));
  }
  if (!writeAll(fd, bytes)) {
    const int err = errno;
    ::close(fd);
    fail("cannot write " + path.string() + " (temporary " + tmp.string() + ")", err);
  }
  if (::close(fd) != 0) {
    const int err = errno;
    fail("cannot write " + path.string() + " (temporary " + tmp.string() + ", on close)", err);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    fail("cannot rename " + tmp.string() + " to " + path.string(), err);
  }
}

}  // namespace terracut
