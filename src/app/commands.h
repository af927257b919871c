// Sub-commands of the `terracut` executable. Each returns the process exit code.
#pragma once

namespace terracut::app {

int cmdRun(int argc, char** argv);      ///< terracut run SCENE.json --out DIR [...]
int cmdFee(int argc, char** argv);      ///< terracut fee --rho_deg ... (2D FEE calculator)
int cmdCompare(int argc, char** argv);  ///< terracut compare A.png B.png [...]
int cmdKeys(int argc, char** argv);     ///< terracut keys [--markdown]: the scene schema

}  // namespace terracut::app
