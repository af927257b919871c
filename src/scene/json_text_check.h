// A pass over JSON text before it is parsed, for the two things the JSON library handles
// badly on hostile input: nesting depth (its dump, used in error messages, recurses: 100,000
// nested arrays overflow the stack) and numbers that overflow a double (its message names
// neither the line nor the key). Everything else (syntax) is left to the parser.
#pragma once

#include <string>

namespace terracut {

/// Deepest nesting of arrays and objects a scene document may have (the schema needs 5).
constexpr int kMaxJsonDepth = 64;

/// Throws SceneError (key path of the offending value, when known) naming `source`, the line
/// and the column, when the text nests deeper than kMaxJsonDepth or holds a number whose
/// magnitude does not fit a double (1e999). Malformed text is not an error here.
void checkJsonText(const std::string& text, const std::string& source);

}  // namespace terracut
