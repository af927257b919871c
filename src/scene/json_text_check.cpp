#include "scene/json_text_check.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "core/error.h"

namespace terracut {

namespace {

struct Frame {
  bool object = false;
  bool expecting_key = false;  ///< object: the next string is a key
  std::string key;             ///< object: the key of the value being read
  size_t index = 0;            ///< array: index of the element being read
};

std::string pathOf(const std::vector<Frame>& frames) {
  std::string p;
  for (const Frame& f : frames) {
    if (f.object) {
      if (!f.key.empty()) p += (p.empty() ? "" : ".") + f.key;
    } else {
      p += "[" + std::to_string(f.index) + "]";
    }
  }
  return p;
}

bool numberStart(char c) { return c == '-' || (c >= '0' && c <= '9'); }
bool numberChar(char c) {
  return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E';
}

}  // namespace

void checkJsonText(const std::string& text, const std::string& source) {
  std::vector<Frame> frames;
  size_t line = 1, line_start = 0;
  auto where = [&](size_t pos) {
    return source + ": line " + std::to_string(line) + ", column " + std::to_string(pos - line_start + 1);
  };
  size_t i = 0;
  const size_t n = text.size();
  while (i < n) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      line_start = i + 1;
      ++i;
    } else if (c == '"') {
      const size_t start = ++i;
      while (i < n && text[i] != '"') {
        if (text[i] == '\\') ++i;  // the escaped character cannot close the string
        if (i < n && text[i] == '\n') {
          ++line;
          line_start = i + 1;
        }
        ++i;
      }
      if (!frames.empty() && frames.back().object && frames.back().expecting_key) {
        // Keys are only used for the message: keep them short.
        frames.back().key = text.substr(start, std::min<size_t>(i - start, 64));
        frames.back().expecting_key = false;
      }
      ++i;  // the closing quote (or the end)
    } else if (c == '{' || c == '[') {
      if (int(frames.size()) >= kMaxJsonDepth) {
        throw SceneError(pathOf(frames), where(i) + ": nesting deeper than " + std::to_string(kMaxJsonDepth) +
                                             " levels of arrays and objects");
      }
      Frame f;
      f.object = c == '{';
      f.expecting_key = f.object;
      frames.push_back(f);
      ++i;
    } else if (c == '}' || c == ']') {
      if (!frames.empty()) frames.pop_back();
      ++i;
    } else if (c == ',') {
      if (!frames.empty()) {
        Frame& f = frames.back();
        if (f.object) {
          f.expecting_key = true;
          f.key.clear();
        } else {
          ++f.index;
        }
      }
      ++i;
    } else if (numberStart(c)) {
      const size_t start = i;
      while (i < n && numberChar(text[i])) ++i;
      const std::string tok = text.substr(start, std::min<size_t>(i - start, 400));
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() && std::isinf(v)) {
        const std::string shown = tok.size() > 40 ? tok.substr(0, 37) + "..." : tok;
        throw SceneError(pathOf(frames), where(start) + ": the number " + shown +
                                             " is too large for a double (|x| > 1.8e308)");
      }
    } else {
      ++i;
    }
  }
}

}  // namespace terracut
