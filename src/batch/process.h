// Child processes of a batch: fork/exec of `terracut run` in its own process group (so a
// timeout or a stop reaches everything it started), stderr to a log file, and the exit
// status and peak memory from wait4 (getrusage of the child).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace terracut::batch {

struct ChildResult {
  int exit_code = -1;      ///< exit status, or 128 + signal when killed
  int signal = 0;          ///< the signal that killed it (0: exited)
  double peak_rss_mb = 0;  ///< ru_maxrss of the child [MiB]
};

/// fork + execv(binary, args); stdout and stderr go to `log` (truncated). The child gets its
/// own process group. Throws Error when fork fails; a failing exec exits the child with 127.
pid_t spawn(const std::filesystem::path& binary, const std::vector<std::string>& args,
            const std::filesystem::path& log);
/// Non-blocking wait4 on any child: returns its pid (and fills r), 0 when none has ended.
pid_t reapAny(ChildResult& r);
/// Non-blocking wait4 on one child: its pid when it has ended (r filled), else 0.
pid_t tryReap(pid_t pid, ChildResult& r);
/// Blocking wait4 on one child.
ChildResult reap(pid_t pid);
/// Send a signal to a child's process group.
void signalGroup(pid_t pid, int sig);
/// First line of a text file that looks like an error ("error"), else its last non-empty line.
std::string errorLine(const std::filesystem::path& log);
/// Monotonic clock [s].
double nowSeconds();

}  // namespace terracut::batch
