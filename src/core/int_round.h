// floor and ceil to int, inline. Without SSE4.1 (the default x86-64 target) std::floor and
// std::ceil are calls into libm; the carve's column clip, the slicing and the slope march take
// them per column, P_t point and cell (docs/performance.md). Exact for |x| < 2^31; callers
// keep x in that range (as int(std::floor(x)) requires too).
#pragma once

namespace terracut {

inline int floorInt(double x) {
  const int i = int(x);  // truncates towards zero
  return i - (double(i) > x);
}
inline int ceilInt(double x) {
  const int i = int(x);
  return i + (double(i) < x);
}

}  // namespace terracut
