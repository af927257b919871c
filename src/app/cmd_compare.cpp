// Placeholder until the compare command lands.
#include "app/commands.h"
#include "core/error.h"

namespace terracut::app {
int cmdCompare(int, char**) { throw Error("'compare' is not implemented yet"); }
}  // namespace terracut::app
