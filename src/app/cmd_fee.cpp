// Placeholder until the fee command lands.
#include "app/commands.h"
#include "core/error.h"

namespace terracut::app {
int cmdFee(int, char**) { throw Error("'fee' is not implemented yet"); }
}  // namespace terracut::app
