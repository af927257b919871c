#include "batch/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>

#include "core/error.h"

namespace terracut::batch {

pid_t spawn(const std::filesystem::path& binary, const std::vector<std::string>& args,
            const std::filesystem::path& log) {
  // Everything the child needs is prepared before fork (no allocation after it).
  std::vector<std::string> all = {binary.string()};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log_s = log.string();
  // The stop signals are blocked from before the fork until the child has its default
  // dispositions: a SIGTERM the batch sent right after the fork (a stop, a failure of the next
  // run's folder) reached the child while it still had the batch's handler, which only set a
  // flag in the child's copy, and the run went on to its end (a run of `sleep 60` held its
  // batch for 60 s). Blocked, the signal waits and then takes its default action.
  sigset_t stops, old_mask;
  sigemptyset(&stops);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&stops, sig);
  ::pthread_sigmask(SIG_BLOCK, &stops, &old_mask);
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
    throw Error(std::string("fork failed: ") + std::strerror(err));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    // Default dispositions: the batch's own SIGINT/SIGTERM/SIGHUP handlers must not be
    // inherited (an ignored SIGHUP, under nohup, stays ignored).
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    struct sigaction hup{};
    if (::sigaction(SIGHUP, nullptr, &hup) == 0 && hup.sa_handler != SIG_IGN) ::signal(SIGHUP, SIG_DFL);
    ::signal(SIGPIPE, SIG_DFL);  // terracut ignores it (app/main.cpp); an exec keeps an ignored signal
    ::sigprocmask(SIG_SETMASK, &old_mask, nullptr);
    const int fd = ::open(log_s.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      ::close(fd);
    }
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, 0);
    ::execv(argv[0], argv.data());
    const char msg[] = "error: exec of the terracut binary failed\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from the parent: no race with an early signalGroup
  ::pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
  return pid;
}

namespace {
ChildResult decode(int status, const rusage& ru) {
  ChildResult r;
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.signal = WTERMSIG(status);
    r.exit_code = 128 + r.signal;
  }
  r.peak_rss_mb = double(ru.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
  return r;
}
}  // namespace

pid_t reapAny(ChildResult& r) {
  int status = 0;
  rusage ru{};
  const pid_t pid = ::wait4(-1, &status, WNOHANG, &ru);
  if (pid <= 0) return 0;
  r = decode(status, ru);
  return pid;
}

pid_t tryReap(pid_t pid, ChildResult& r) {
  int status = 0;
  rusage ru{};
  const pid_t got = ::wait4(pid, &status, WNOHANG, &ru);
  if (got <= 0) return 0;
  r = decode(status, ru);
  return got;
}

ChildResult reap(pid_t pid) {
  int status = 0;
  rusage ru{};
  while (::wait4(pid, &status, 0, &ru) < 0) {
    if (errno != EINTR) throw Error(std::string("wait4 failed: ") + std::strerror(errno));
  }
  return decode(status, ru);
}

void signalGroup(pid_t pid, int sig) {
  if (pid > 0) ::kill(-pid, sig);
}

std::string errorLine(const std::filesystem::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find("error") != std::string::npos) return line;
    if (!line.empty()) last = line;
  }
  return last;
}

double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace terracut::batch
