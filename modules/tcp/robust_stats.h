// Robust statistics for outlier rejection in the TCP solvers: medians, the
// MAD scale, tails and quantiles of the normal and chi-square laws (any
// degrees of freedom, Boost.Math), and the outlier test the `contact` method
// states in its report:
//
//   A residual e_i with weight w_i (w_i = frames averaged into it) is
//   standardised as z_i = e_i sqrt(w_i) / s, with s a robust scale (1.4826
//   MAD for signed 1-D residuals; sqrt(median(z^2) / 2.366) per axis for 3-D
//   residual norms, 2.366 being the median of chi-square with 3 dof). It is
//   rejected when z_i^2 exceeds the (1 - alpha / n) quantile of chi-square
//   with 1 or 3 dof: a Bonferroni-corrected test, so that with Gaussian
//   residuals the chance of rejecting any good residual of the n is at most
//   alpha.
#pragma once

#include <vector>

namespace retrotrack {

// Median of chi-square with 3 degrees of freedom.
constexpr double kChiSquare3Median = 2.365973884375338;

// Median of values (copied; NaN-free input).
double Median(std::vector<double> values);
// 1.4826 * median(|v - median(v)|): the standard deviation for Gaussian data.
double MadScale(const std::vector<double>& values);

// Upper quantile z of the standard normal law: P(Z > z) = upper_tail, which
// must be in (0, 1).
double NormalUpperQuantile(double upper_tail);
// Upper tail P(X > x) of chi-square with dof >= 1 degrees of freedom.
double ChiSquareUpperTail(int dof, double x);
// x with P(X > x) = upper_tail for chi-square with dof >= 1 degrees of
// freedom; upper_tail must be in (0, 1).
double ChiSquareUpperQuantile(int dof, double upper_tail);

struct OutlierTestResult {
  std::vector<bool> inlier;  // per residual
  double scale = 0.0;        // robust scale s (mm, per axis for dof 3)
  double threshold = 0.0;    // rejection bound on |z| (i.e. sqrt of the quantile)
  int num_rejected = 0;
};

// residuals: signed (dof 1) or non-negative norms of 3-D residuals (dof 3);
// other dof are not supported (the scale is defined for these two).
// weights may be empty (all 1). The scale is at least min_scale.
// `active` (may be empty: all) selects the residuals that determine the scale;
// all residuals are tested. num_parameters (fitted to these residuals)
// inflates the scale by sqrt(m / (m - p)), m = dof * n, since residuals of a
// least-squares fit are smaller than the errors.
OutlierTestResult BonferroniOutlierTest(const std::vector<double>& residuals,
                                        const std::vector<double>& weights, int dof,
                                        double family_alpha, double min_scale,
                                        const std::vector<bool>& active = {},
                                        int num_parameters = 0);

}  // namespace retrotrack
