#include "app/cli_support.h"

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>

#include "core/error.h"
#include "scene/schema.h"

namespace terracut::app {

double parseFiniteNumber(const std::string& text, const std::string& flag) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  // strtod accepts "inf", "nan" and overflows to inf: none of them is a usable input. It also
  // reads hexadecimal ("0x10" was 16) and skips leading blanks: decimals only, as in a scene
  // file (JSON numbers).
  const bool decimal = !text.empty() && (std::isdigit(static_cast<unsigned char>(text[0])) || text[0] == '-' ||
                                         text[0] == '+' || text[0] == '.') &&
                       text.find_first_of("xX") == std::string::npos;
  if (!decimal || end == text.c_str() || *end != '\0' || !std::isfinite(v))
    throw Error(flag + ": '" + text + "' is not a finite number");
  return v;
}

std::string rangeText(const NumberRange& r) {
  auto bound = [](double x) {
    return std::abs(x) >= 1e300 ? std::string(x > 0 ? "inf" : "-inf") : schema::formatNumber(x);
  };
  return std::string(r.lo_open ? "(" : "[") + bound(r.lo) + ", " + bound(r.hi) + (r.hi_open ? ")" : "]");
}

CLI::Option* addNumber(CLI::App& app, const std::string& name, double& target, const std::string& description,
                       const NumberRange& range) {
  const std::string def = std::isfinite(target) ? schema::formatNumber(target) : "";  // NaN: no default
  auto* opt = app.add_option_function<std::string>(
      name,
      [&target, name, range](const std::string& text) {
        double v = 0.0;
        try {
          v = parseFiniteNumber(text, name);
        } catch (const Error& e) {
          throw CLI::ValidationError(e.what());
        }
        const bool lo_ok = range.lo_open ? v > range.lo : v >= range.lo;
        const bool hi_ok = range.hi_open ? v < range.hi : v <= range.hi;
        if (!lo_ok || !hi_ok)
          throw CLI::ValidationError(name + ": " + text + " is outside " + rangeText(range));
        if (range.integer && v != std::floor(v))
          throw CLI::ValidationError(name + ": " + text + " is not a whole number");
        target = v;
      },
      description + " " + rangeText(range));
  opt->type_name(range.integer ? "INT" : "NUMBER");
  if (!def.empty()) opt->default_str(def);
  return opt;
}

CLI::Validator integerIn(long long lo, long long hi) {
  const std::string text = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, text](std::string& value) {
        long long v = 0;
        const char* end = value.data() + value.size();
        const auto [ptr, ec] = std::from_chars(value.data(), end, v);
        if (value.empty() || ec != std::errc() || ptr != end || v < lo || v > hi)
          return "'" + value + "' is not an integer in " + text;
        return std::string();
      },
      "INT in " + text);
}

void writeStdout(const std::string& text) {
  errno = 0;
  const size_t n = std::fwrite(text.data(), 1, text.size(), stdout);
  if (n == text.size() && std::fflush(stdout) == 0) return;
  const int err = errno;
  throw OutputError("cannot write the standard output: " + osReason(err));
}

void runCommand(const std::string& command, int& exit_code, const std::function<int()>& body) {
  try {
    exit_code = body();
  } catch (const Error& e) {
    std::fprintf(stderr, "terracut %s: error: %s\n", command.c_str(), e.what());
    exit_code = 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "terracut %s: error: out of memory (see --max-memory and the resource limits in docs/hostile_input.md)\n",
                 command.c_str());
    exit_code = 1;
  } catch (const std::exception& e) {  // OutputError among them: not an Error, a runtime failure
    std::fprintf(stderr, "terracut %s: error: %s\n", command.c_str(), e.what());
    exit_code = 1;
  }
}

}  // namespace terracut::app
