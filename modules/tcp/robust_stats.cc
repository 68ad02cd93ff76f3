#include "modules/tcp/robust_stats.h"

#include <algorithm>
#include <cmath>

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>

#include "modules/core/check.h"

namespace retrotrack {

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

// Boost.Math's distributions are accurate to a few ulp; upper tails go
// through complement() so that tails of 1e-10 keep their digits.
double NormalUpperQuantile(double upper_tail) {
  THROW_CHECK(upper_tail > 0.0 && upper_tail < 1.0);
  return boost::math::quantile(
      boost::math::complement(boost::math::normal(), upper_tail));
}

double ChiSquareUpperTail(int dof, double x) {
  THROW_CHECK_GE(dof, 1);
  if (x <= 0.0) return 1.0;
  return boost::math::cdf(boost::math::complement(boost::math::chi_squared(dof), x));
}

double ChiSquareUpperQuantile(int dof, double upper_tail) {
  THROW_CHECK_GE(dof, 1);
  THROW_CHECK(upper_tail > 0.0 && upper_tail < 1.0);
  return boost::math::quantile(
      boost::math::complement(boost::math::chi_squared(dof), upper_tail));
}

OutlierTestResult BonferroniOutlierTest(const std::vector<double>& residuals,
                                        const std::vector<double>& weights, int dof,
                                        double family_alpha, double min_scale,
                                        const std::vector<bool>& active,
                                        int num_parameters) {
  // The robust scale below is defined for signed residuals and 3-D norms.
  THROW_CHECK(dof == 1 || dof == 3);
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
