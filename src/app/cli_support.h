// What the subcommands share on top of CLI11: the one number parser of the command line
// (finite decimals only, so that "1e999", "nan" and "inf" are errors naming the flag in every
// command), range-checked number flags, and the wrapper that turns a command's exceptions
// into its exit code and message.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace terracut::app {

/// The whole of `text` as a finite double in decimal notation (strtod's decimal syntax: no
/// hexadecimal, no leading blanks, nothing after it); throws
/// terracut::Error "FLAG: 'TEXT' is not a finite number" otherwise.
double parseFiniteNumber(const std::string& text, const std::string& flag);

struct NumberRange {
  double lo = -1e300, hi = 1e300;
  bool lo_open = false, hi_open = false;
  bool integer = false;  ///< the value must be a whole number
};

/// Register `name` (e.g. "--depth") as a number flag stored in `target`, parsed with
/// parseFiniteNumber and checked against `range`; the help shows `range` and the default
/// (the value of `target` at registration). Errors name the flag.
CLI::Option* addNumber(CLI::App& app, const std::string& name, double& target, const std::string& description,
                       const NumberRange& range);

/// A CLI11 check of an integer flag: the whole value a decimal integer in [lo, hi], else
/// "'VALUE' is not an integer in [LO, HI]" (CLI11 puts the flag's name before it). CLI11's own
/// Range said "abc not in range 1 to 1024" for a value that is no number at all.
CLI::Validator integerIn(long long lo, long long hi);

/// Run `body` and store its exit code; terracut::Error (bad input) prints
/// "terracut CMD: error: ..." and stores 2; OutputError (an output the file system did not
/// take: a full disk, with the OS's reason) and any other exception print the same way and
/// store 1 (a runtime failure).
void runCommand(const std::string& command, int& exit_code, const std::function<int()>& body);

/// Write `text` to stdout and flush it; throws OutputError "cannot write the standard output:
/// REASON" when that fails (`> /dev/full`, a full disk), so the command exits 1, not 0 with its
/// output lost. main() also checks stdout at exit (what CLI11 prints: --help).
void writeStdout(const std::string& text);

/// "[lo, hi]" with open ends and infinities written as in the scene key docs.
std::string rangeText(const NumberRange& range);

}  // namespace terracut::app
