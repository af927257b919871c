// terracut: the command-line front end. One CLI11 parser; each subcommand registers itself
// (app/commands.h) and stores its exit code. Usage errors print the message and a pointer
// to --help and exit 2. The standard output is an output too (fee's and compare's JSON,
// keys' table, --help): one that cannot be written is a runtime failure, exit 1.
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "app/commands.h"
#include "core/error.h"

namespace {

/// Flush stdout and turn a failed write (`> /dev/full`, a full disk) into exit 1 with the
/// OS's reason; it exited 0 with the output lost. A bad-input or mismatch code is kept. The
/// commands write through writeStdout (app/cli_support.h), which reports their own failures;
/// this catches what CLI11 prints (--help) and anything else left in the buffer.
int finishStdout(int code) {
  errno = 0;
  if (std::fflush(stdout) == 0 && !std::ferror(stdout)) return code;
  if (code != 0) return code;  // the failure, a writeStdout among them, is reported already
  const int err = errno;
  std::fprintf(stderr, "terracut: error: cannot write the standard output: %s\n", terracut::osReason(err).c_str());
  return 1;
}

int runMain(int argc, char** argv) {
  // A closed reader of stderr or stdout (`terracut run ... 2>&1 | head -1`, a dropped ssh
  // session) killed a run with SIGPIPE at its next progress line, leaving its staging folder
  // behind. Ignored, such a write fails (EPIPE) and the command goes on to its end and its
  // exit code. The batch's children get the default back (batch/process.cpp).
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App root("terracut: level set soil, FEE cutting forces, particles and rendering", "terracut");
  root.require_subcommand(1);
  root.footer("Run 'terracut COMMAND --help' for the options of a command. Exit codes: 0 ok, 1 runtime "
              "failure, 2 bad input or usage; run: 130/143 when interrupted.");
  int exit_code = 0;
  terracut::app::addRunCommand(root, exit_code);
  terracut::app::addFeeCommand(root, exit_code);
  terracut::app::addCompareCommand(root, exit_code);
  terracut::app::addKeysCommand(root, exit_code);
  terracut::app::addBatchCommand(root, exit_code);
  terracut::app::addStudyCommand(root, exit_code);
  // A first word that names no command: say so (CLI11 would only say that one is required).
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CLI::App* sub : root.get_subcommands([](CLI::App*) { return true; })) {
      known = known || sub->check_name(argv[1]);
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "terracut: error: unknown command '%s' (commands: %s)\n", argv[1], names.c_str());
      std::fprintf(stderr, "Run 'terracut --help' for usage.\n");
      return 2;
    }
  }
  try {
    root.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string cmd;
    for (const CLI::App* sub : root.get_subcommands()) cmd = sub->get_name();
    std::fprintf(stderr, "terracut%s%s: error: %s\n", cmd.empty() ? "" : " ", cmd.c_str(), e.what());
    std::fprintf(stderr, "Run 'terracut%s%s --help' for usage.\n", cmd.empty() ? "" : " ", cmd.c_str());
    return 2;
  }
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) { return finishStdout(runMain(argc, argv)); }
