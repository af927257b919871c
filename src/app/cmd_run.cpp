// Placeholder until the run command lands.
#include "app/commands.h"
#include "core/error.h"

namespace terracut::app {
int cmdRun(int, char**) { throw Error("'run' is not implemented yet"); }
}  // namespace terracut::app
