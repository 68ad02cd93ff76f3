// The blurred edge of a disc's image: the normal cdf (and pdf) of the
// signed distance to the rim over the blur, from a table (the model fits
// evaluate it for every pixel of every target). Shared by the detector's
// optional model fit and the deblending of merged images.
#pragma once

#include <cmath>

namespace retrotrack {

// Normal pdf and cdf for the edge model, from a table (the fit evaluates
// them for every pixel of every target).
struct EdgeTables {
  static constexpr double kRange = 8.0;
  static constexpr int kSize = 4096;
  float cdf[kSize + 2], pdf[kSize + 2];
  double scale;
  EdgeTables() {
    scale = kSize / (2 * kRange);
    for (int i = 0; i < kSize + 2; ++i) {
      const double z = -kRange + i / scale;
      cdf[i] = static_cast<float>(0.5 * std::erfc(-z / std::sqrt(2.0)));
      pdf[i] = static_cast<float>(std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI));
    }
  }
  void Eval(double z, double* c, double* d) const {
    double t = (z + kRange) * scale;
    if (t <= 0) {
      *c = 0;
      *d = 0;
      return;
    }
    if (t >= kSize) {
      *c = 1;
      *d = 0;
      return;
    }
    const int i = static_cast<int>(t);
    const double f = t - i;
    *c = cdf[i] + f * (cdf[i + 1] - cdf[i]);
    *d = pdf[i] + f * (pdf[i + 1] - pdf[i]);
  }
};

inline const EdgeTables& Edges() {
  static const EdgeTables tables;
  return tables;
}

}  // namespace retrotrack
