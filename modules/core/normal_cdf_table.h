// The standard normal cdf and pdf from a table on [-8, 8], linearly
// interpolated, for inner loops that evaluate them for every pixel: the
// renderer's pixel integrals of the PSF (modules/sim) and the blurred-edge
// models of the detector (modules/detect). With 4096 intervals the cdf's
// error is below 1e-6, with 8192 below 2e-7, far under the 8- and 16-bit
// quantisation.
#pragma once

#include <cmath>

namespace retrotrack {

template <int Size>
struct NormalCdfTable {
  static constexpr double kRange = 8.0;
  float cdf[Size + 2], pdf[Size + 2];
  double scale;  // table steps per unit of z

  NormalCdfTable() {
    scale = Size / (2 * kRange);
    for (int i = 0; i < Size + 2; ++i) {
      const double z = -kRange + i / scale;
      cdf[i] = static_cast<float>(0.5 * std::erfc(-z / std::sqrt(2.0)));
      pdf[i] = static_cast<float>(std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI));
    }
  }

  // Phi(z).
  double Cdf(double z) const {
    const double t = (z + kRange) * scale;
    if (t <= 0) return 0.0;
    if (t >= Size) return 1.0;
    const int i = static_cast<int>(t);
    const double f = t - i;
    return cdf[i] + f * (cdf[i + 1] - cdf[i]);
  }

  // *c = Phi(z), *d = phi(z) (0 and 0, or 1 and 0, beyond the range).
  void Eval(double z, double* c, double* d) const {
    const double t = (z + kRange) * scale;
    if (t <= 0) {
      *c = 0;
      *d = 0;
      return;
    }
    if (t >= Size) {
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

}  // namespace retrotrack
