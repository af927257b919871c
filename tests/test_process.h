// Runs a shell command line from a test and captures what it writes to the pipe: the tests
// that run the built binary (TERRACUT_BINARY) and read its output. Header-only, no project
// dependencies, so that every test module can use it.
#pragma once

#include <doctest/doctest.h>

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace terracut::test {

struct CapturedCommand {
  int code = -1;    ///< exit status; -1 when the command did not exit normally
  std::string out;  ///< what it wrote to the pipe (its stdout, and stderr with "2>&1")
};

/// popen(command) to its end: its whole output and its exit status.
inline CapturedCommand captureCommand(const std::string& command) {
  CapturedCommand r;
  FILE* p = ::popen(command.c_str(), "r");
  REQUIRE_MESSAGE(p != nullptr, "cannot run: " << command);
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace terracut::test
