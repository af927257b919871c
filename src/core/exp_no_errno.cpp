#include "core/exp_no_errno.h"

#include <cmath>

#if defined(__GLIBC__)
#include <dlfcn.h>
#endif

namespace terracut {
namespace {

double stdExp(double x) { return std::exp(x); }

ExpFunction findExp() {
#if defined(__GLIBC__)
  // RTLD_DEFAULT: the libm this process already links (std::exp's); GLIBC_2.15 is the
  // version the symbol was exported under.
  if (void* f = dlvsym(RTLD_DEFAULT, "__exp_finite", "GLIBC_2.15")) return reinterpret_cast<ExpFunction>(f);
#endif
  return &stdExp;
}

}  // namespace

// At namespace scope, resolved when the library loads (a function-local static would cost a
// guard check per call).
const ExpFunction kExpNoErrno = findExp();

bool expNoErrnoIsDirect() { return kExpNoErrno != &stdExp; }

}  // namespace terracut
