// Numbers as messages show them.
#pragma once

#include <cstdio>
#include <string>

namespace untangle {

/// `x` in %g style with `digits` significant digits: short, and exact enough to find the value
/// in the file (9 digits round-trip a float).
inline std::string formatNumber(double x, int digits = 6) {
  char text[40];
  std::snprintf(text, sizeof text, "%.*g", digits, x);
  return text;
}

}  // namespace untangle
