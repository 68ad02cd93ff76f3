// Fixed-point text of numbers and vectors for the TCP module's messages,
// warnings and summaries (printf "%.*f", so figures read the same everywhere).
#pragma once

#include <cstdio>
#include <string>

#include <Eigen/Core>

namespace retrotrack {

inline std::string Fixed(double v, int decimals) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", decimals, v);
  return text;
}

// "x y z", each with `decimals` decimals.
inline std::string VectorText(const Eigen::Vector3d& v, int decimals) {
  return Fixed(v.x(), decimals) + " " + Fixed(v.y(), decimals) + " " +
         Fixed(v.z(), decimals);
}

}  // namespace retrotrack
