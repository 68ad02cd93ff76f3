// Sphere fits: the estimators the TCP methods are built from (pivot fits,
// their counterpart for a point on a moving tool, are in pivot_fit.h).
//
// Every fit returns the centre, the radius, the RMS of the orthogonal
// residuals e_i = |x_i - c| - r and a first-order covariance
// s^2 (J^T W J)^-1 of the estimated parameters, with J the Jacobian of the
// residuals, W the weights and s^2 = sum w_i e_i^2 / (n - p) the residual
// variance. Weights are relative inverse variances (a point averaged from k
// frames has weight k); empty weights mean 1 for every point.
//
//   SphereFit fit = FitSphereFixedRadius(points, 3.0);
//   std::cout << fit.centre.transpose() << " +- "
//             << fit.covariance.diagonal().head<3>().cwiseSqrt().transpose();
//
// Fits throw InputError for too few points or a degenerate configuration
// (coplanar points for a free sphere).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

namespace retrotrack {

struct SphereFit {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius_mm = 0.0;
  double rms_mm = 0.0;  // RMS of the weighted orthogonal residuals of the inliers
  // Covariance of (cx, cy, cz, r), mm^2. The radius row and column are zero
  // when the radius was fixed.
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  // Ratio of the largest to the smallest singular value of sqrt(W) J with
  // respect to the centre: large means the points cover too small a cap.
  double condition_number = 0.0;
  int num_points = 0;
  std::vector<bool> inlier;  // robust fits: points kept; others: all true
  bool converged = true;
};

// Algebraic fit: |x|^2 = 2 c.x + d linear in (c, d), r^2 = d + |c|^2
// (equations 2 to 6 of Xue et al.), on data centred at their centroid and
// scaled to unit RMS distance, so that the normal equations are well
// conditioned. Needs 4 non-coplanar points. The covariance is that of the
// orthogonal residuals at the returned sphere.
SphereFit FitSphereAlgebraic(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<double>& weights = {});

// Geometric fit: minimises sum w_i (|x_i - c| - r)^2 over (c, r) by
// Levenberg-Marquardt, started from `initial` (centre, radius) or from the
// algebraic fit.
SphereFit FitSphereGeometric(
    const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights = {},
    const std::optional<Eigen::Vector4d>& initial = std::nullopt);

// Geometric fit with the radius known: minimises sum w_i (|x_i - c| - r)^2
// over c. Needs 3 points. Without `initial_centre` it starts from the
// algebraic centre (when defined) and from the two centres at distance r
// from the centroid along the normal of the points' best plane, and keeps
// the best; a cap of a sphere has a mirror solution on the other side.
// radius_mm = 0 is the centroid (the points scatter about one point).
SphereFit FitSphereFixedRadius(
    const std::vector<Eigen::Vector3d>& points, double radius_mm,
    const std::vector<double>& weights = {},
    const std::optional<Eigen::Vector3d>& initial_centre = std::nullopt);

struct RobustFitOptions {
  // Known radius (FitSphereFixedRadius) or free radius (FitSphereGeometric).
  std::optional<double> radius_mm;
  int num_samples = 300;       // RANSAC minimal sets drawn
  uint64_t seed = 1;           // of the sampling: results are reproducible
  double family_alpha = 0.01;  // of the Bonferroni outlier test (robust_stats.h)
  double min_scale_mm = 1e-4;  // floor of the robust scale (exact data)
  int max_iterations = 10;     // of rejection and refit

  void Check() const;  // throws OptionError naming the field
};

// Robust sphere fit: RANSAC over minimal sets (4 points free, 3 points fixed
// radius; up to two candidate spheres each) scored by the least median of
// squared residuals, which needs no threshold; then least squares on the
// points within 2.5 robust sigma, then repeated Bonferroni outlier tests on
// all points and refits until the inlier set no longer changes.
SphereFit FitSphereRobust(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<double>& weights,
                          const RobustFitOptions& options);

// Signed orthogonal residuals |x_i - c| - r.
std::vector<double> SphereResiduals(const std::vector<Eigen::Vector3d>& points,
                                    const Eigen::Vector3d& centre, double radius_mm);

}  // namespace retrotrack
