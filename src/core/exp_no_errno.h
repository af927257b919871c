// exp(x) without the errno wrapper: the same function, and so the same value, as std::exp,
// called one level lower where the C library allows it (docs/performance.md, "Fewer
// instructions in the slope march").
//
// glibc's exp is a wrapper: it calls the exponential proper (chosen for the CPU when the
// library loads: an FMA version on this project's machines) and then sets errno on overflow
// or underflow. The slope march takes an exp() per sample and slice (~3,500 per lane and step
// in experiments/excavator_cut.json), and the wrapper's call, checks and return were 4 % of
// the slope phase's time there. glibc also exports the exponential proper as the compatibility
// symbol __exp_finite (version GLIBC_2.15, kept for binaries linked against it); expNoErrno
// looks it up once, at load time, with dlvsym, and calls it through a pointer. Without glibc,
// or when the lookup fails, it calls std::exp. Either way the value is std::exp's, bit for bit
// (tests/core/test_exp_no_errno.cpp compares them); only errno is not set, which no caller
// reads.
#pragma once

namespace terracut {

using ExpFunction = double (*)(double);

/// The function expNoErrno calls: __exp_finite when found, else a call of std::exp.
extern const ExpFunction kExpNoErrno;
/// Whether kExpNoErrno is the C library's __exp_finite (for tests and logs).
bool expNoErrnoIsDirect();

inline double expNoErrno(double x) { return kExpNoErrno(x); }

}  // namespace terracut
