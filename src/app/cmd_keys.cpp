// Placeholder until the keys command lands.
#include "app/commands.h"
#include "core/error.h"

namespace terracut::app {
int cmdKeys(int, char**) { throw Error("'keys' is not implemented yet"); }
}  // namespace terracut::app
