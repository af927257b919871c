// Sub-commands of the `terracut` executable. Each returns the process exit code.
#pragma once

namespace CLI {
class App;
}

namespace terracut::app {

int cmdRun(int argc, char** argv);      ///< terracut run SCENE.json --out DIR [...]
int cmdFee(int argc, char** argv);      ///< terracut fee --rho_deg ... (2D FEE calculator)
int cmdCompare(int argc, char** argv);  ///< terracut compare A.png B.png [...]
int cmdKeys(int argc, char** argv);     ///< terracut keys [--markdown]: the scene schema

/// CLI11 subcommands: register on `root`; the callback stores the exit code (0 ok, 1 runtime
/// failure, 2 bad input/usage) in exit_code.
void addBatchCommand(CLI::App& root, int& exit_code);  ///< terracut batch PLAN --out DIR [...]
void addStudyCommand(CLI::App& root, int& exit_code);  ///< terracut study PLAN --out DIR [...]

}  // namespace terracut::app
