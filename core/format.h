// Number formatting for error messages (shortest round-trip form, "NaN" for NaN).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace hexmesh::detail {

inline std::string Num(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  char buf[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

}  // namespace hexmesh::detail
