// terracut: the command-line front end. Errors from the library arrive as exceptions; they
// are printed here and turned into a non-zero exit code.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "app/commands.h"
#include "core/error.h"

namespace {

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: terracut <command> [options]\n"
               "\n"
               "commands:\n"
               "  run SCENE.json --out DIR [--set key.path=value ...] [--no-render] [--slices]\n"
               "                     step a scene; writes forces.json, summary.json,\n"
               "                     scene.resolved.json, timings.json and frames/\n"
               "  fee --rho_deg R --alpha_deg A ... evaluate the 2D FEE model (see fee --help)\n"
               "  compare A.png B.png [--tol T] [--max-fraction F] [--diff OUT.png]\n"
               "  keys [--markdown]  list every scene key with its unit and default\n"
               "  batch PLAN.json --out DIR [--jobs N] [--resume] [--slurm ...]   (see batch --help)\n"
               "  study PLAN.json --out DIR [--jobs N]   speed against error (see study --help)\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string cmd = argv[1];
  if (cmd == "batch" || cmd == "study") {  // CLI11 commands (docs/batch.md)
    CLI::App root{"terracut"};
    root.require_subcommand(1, 1);
    int exit_code = 0;
    terracut::app::addBatchCommand(root, exit_code);
    terracut::app::addStudyCommand(root, exit_code);
    try {
      root.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return root.exit(e) == 0 ? 0 : 2;
    }
    return exit_code;
  }
  try {
    if (cmd == "run") return terracut::app::cmdRun(argc - 1, argv + 1);
    if (cmd == "fee") return terracut::app::cmdFee(argc - 1, argv + 1);
    if (cmd == "compare") return terracut::app::cmdCompare(argc - 1, argv + 1);
    if (cmd == "keys") return terracut::app::cmdKeys(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "terracut %s: error: %s\n", cmd.c_str(), e.what());
    return 2;
  }
  std::fprintf(stderr, "terracut: unknown command '%s'\n\n", cmd.c_str());
  usage(stderr);
  return 2;
}
