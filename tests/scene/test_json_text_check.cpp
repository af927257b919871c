// scene/json_text_check.h: nesting depth and overflowing numbers are refused before parsing,
// with the source, line, column and key path; everything else passes through.
#include <doctest/doctest.h>

#include <string>

#include "core/error.h"
#include "scene/json_text_check.h"

using namespace terracut;

namespace {

std::string errorOf(const std::string& text) {
  try {
    checkJsonText(text, "f.json");
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("checkJsonText: depth limit counts arrays and objects") {
  const int d = kMaxJsonDepth;
  CHECK(errorOf(std::string(d, '[') + std::string(d, ']')) == "");
  const std::string deep = errorOf(std::string(d + 1, '[') + std::string(d + 1, ']'));
  CHECK(deep.find("nesting deeper than 64") != std::string::npos);
  CHECK(deep.find("f.json: line 1, column 65") != std::string::npos);
  // Brackets inside strings do not count, escaped quotes do not end a string.
  CHECK(errorOf("{\"a\": \"" + std::string(200, '[') + "\\\"" + std::string(200, '{') + "\"}") == "");
}

TEST_CASE("checkJsonText: a number beyond a double names line, column and key path") {
  const std::string e = errorOf("{\n \"soil\": {\"c\": 1},\n \"tool\": {\"pose\": {\"position\": [0, 0, -1e999]}}\n}");
  CHECK(e.find("tool.pose.position[2]") == 0);
  CHECK(e.find("f.json: line 3, column 39") != std::string::npos);
  CHECK(e.find("-1e999") != std::string::npos);
  // The largest double and underflow to zero are fine; keys after a comma are tracked.
  CHECK(errorOf("{\"a\": 1.7976931348623157e308, \"b\": 1e-999}") == "");
  CHECK(errorOf("{\"a\": 1, \"b\": 2e308}").find("b: ") == 0);
  // Malformed text is left to the parser.
  CHECK(errorOf("{\"a\": [1, 2") == "");
}
