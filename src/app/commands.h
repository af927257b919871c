// Sub-commands of the `terracut` executable, on CLI11 (one parser for every command: typed,
// range-checked flags, generated --help). Each add*Command registers a subcommand on `root`
// whose callback runs the command and stores its exit code in `exit_code`: 0 ok, 2 bad input
// or usage (the message names the flag, key or file), 1 runtime failure; `terracut run`
// interrupted by SIGINT/SIGTERM stores 130/143.
#pragma once

#include <CLI/CLI.hpp>

namespace terracut::app {

void addRunCommand(CLI::App& root, int& exit_code);      ///< terracut run SCENE.json --out DIR [...]
void addFeeCommand(CLI::App& root, int& exit_code);      ///< terracut fee --rho_deg R --depth D [...]
void addCompareCommand(CLI::App& root, int& exit_code);  ///< terracut compare A.png B.png [...]
void addKeysCommand(CLI::App& root, int& exit_code);     ///< terracut keys [--markdown]
void addBatchCommand(CLI::App& root, int& exit_code);  ///< terracut batch PLAN --out DIR [...]
void addStudyCommand(CLI::App& root, int& exit_code);  ///< terracut study PLAN --out DIR [...]

}  // namespace terracut::app
