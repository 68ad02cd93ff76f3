#include "modules/tcp/robust_stats.h"

#include <algorithm>
#include <cmath>

#include "modules/core/errors.h"

namespace retrotrack {

namespace {

// Bisection of a decreasing function f on [lo, hi] for f(x) = target.
template <typename F>
double SolveDecreasing(F f, double target, double lo, double hi) {
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (f(mid) > target) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + mid);
  return 0.5 * (lower + upper);
}

double MadScale(const std::vector<double>& values) {
  const double m = Median(values);
  std::vector<double> deviations(values.size());
  for (size_t i = 0; i < values.size(); ++i) deviations[i] = std::abs(values[i] - m);
  return 1.482602218505602 * Median(std::move(deviations));
}

double NormalUpperQuantile(double upper_tail) {
  if (!(upper_tail > 0.0 && upper_tail < 1.0)) {
    throw InputError("normal quantile: tail probability must be in (0, 1)");
  }
  return SolveDecreasing([](double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); },
                         upper_tail, -40.0, 40.0);
}

double ChiSquare3UpperTail(double x) {
  if (x <= 0.0) return 1.0;
  return std::erfc(std::sqrt(x / 2.0)) + std::sqrt(2.0 * x / M_PI) * std::exp(-x / 2.0);
}

double ChiSquareUpperQuantile(int dof, double upper_tail) {
  if (dof == 1) {
    const double z = NormalUpperQuantile(upper_tail / 2.0);
    return z * z;
  }
  if (dof == 3) {
    if (!(upper_tail > 0.0 && upper_tail < 1.0)) {
      throw InputError("chi-square quantile: tail probability must be in (0, 1)");
    }
    return SolveDecreasing(ChiSquare3UpperTail, upper_tail, 0.0, 2000.0);
  }
  throw InputError("chi-square quantile: only 1 or 3 degrees of freedom");
}

OutlierTestResult BonferroniOutlierTest(const std::vector<double>& residuals,
                                        const std::vector<double>& weights, int dof,
                                        double family_alpha, double min_scale,
                                        const std::vector<bool>& active,
                                        int num_parameters) {
  const size_t n = residuals.size();
  OutlierTestResult result;
  result.inlier.assign(n, true);
  if (n == 0) return result;
  std::vector<double> scaled(n);
  std::vector<double> for_scale;
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    scaled[i] = residuals[i] * std::sqrt(w);
    if (active.empty() || active[i]) for_scale.push_back(scaled[i]);
  }
  if (dof == 1) {
    result.scale = MadScale(for_scale);
  } else {
    for (double& v : for_scale) v = v * v;
    result.scale = std::sqrt(Median(for_scale) / kChiSquare3Median);
  }
  const double m = static_cast<double>(dof) * static_cast<double>(for_scale.size());
  if (num_parameters > 0 && m > num_parameters) {
    result.scale *= std::sqrt(m / (m - num_parameters));
  }
  result.scale = std::max(result.scale, min_scale);
  result.threshold =
      std::sqrt(ChiSquareUpperQuantile(dof, family_alpha / static_cast<double>(n)));
  for (size_t i = 0; i < n; ++i) {
    const double z = std::abs(scaled[i]) / result.scale;
    if (!(z <= result.threshold)) {
      result.inlier[i] = false;
      ++result.num_rejected;
    }
  }
  return result;
}

}  // namespace retrotrack
