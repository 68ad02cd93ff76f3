// Sphere fits (sphere_fit.h): algebraic, geometric with free or fixed
// radius, and robust (RANSAC + LMedS, then Bonferroni outlier tests).
#include "modules/tcp/sphere_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/tcp/fit_common.h"
#include "modules/tcp/robust_stats.h"

namespace retrotrack {

namespace {

// RANSAC inlier band after LMedS, in robust sigma (Rousseeuw and Leroy).
constexpr double kLmedsInlierSigma = 2.5;

// e = sqrt(w) (|x - c| - r).
struct SphereResidual {
  SphereResidual(const Eigen::Vector3d& x, double sqrt_weight)
      : x_(x), sqrt_weight_(sqrt_weight) {}

  template <typename T>
  bool operator()(const T* centre, const T* radius, T* residual) const {
    const T dx = T(x_[0]) - centre[0];
    const T dy = T(x_[1]) - centre[1];
    const T dz = T(x_[2]) - centre[2];
    residual[0] =
        T(sqrt_weight_) * (ceres::sqrt(dx * dx + dy * dy + dz * dz) - radius[0]);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& x, double sqrt_weight) {
    return new ceres::AutoDiffCostFunction<SphereResidual, 1, 3, 1>(
        new SphereResidual(x, sqrt_weight));
  }

 private:
  const Eigen::Vector3d x_;
  const double sqrt_weight_;
};

// Fills residual statistics and covariance of a sphere fit over the inliers.
void FinishSphereFit(const std::vector<Eigen::Vector3d>& points,
                     const std::vector<double>& weights, bool radius_fixed,
                     SphereFit* fit) {
  const int n = static_cast<int>(points.size());
  const int used = CountInliersOrAll(points.size(), &fit->inlier);
  fit->num_points = used;
  const int p = radius_fixed ? 3 : 4;
  Eigen::MatrixXd J(used, 4);
  double sum_we2 = 0.0, sum_w = 0.0;
  int row = 0;
  for (int i = 0; i < n; ++i) {
    if (!fit->inlier[i]) continue;
    const double w = Weight(weights, i);
    const RadialResidual r = RadialResidualOf(points[i] - fit->centre, fit->radius_mm);
    sum_we2 += w * r.e * r.e;
    sum_w += w;
    J.row(row).head<3>() = -std::sqrt(w) * r.u.transpose();
    J(row, 3) = -std::sqrt(w);
    ++row;
  }
  fit->rms_mm = sum_w > 0 ? std::sqrt(sum_we2 / sum_w) : 0.0;
  const double s2 = used > p ? sum_we2 / (used - p) : 0.0;
  fit->covariance.setZero();
  if (radius_fixed && fit->radius_mm == 0.0) {
    // The points scatter about one point: the weighted mean, whose per-axis
    // variance is s^2 / sum w with s^2 the per-axis residual variance.
    const double s2_axis = used > 1 ? sum_we2 / (3.0 * (used - 1)) : 0.0;
    fit->covariance.topLeftCorner<3, 3>() =
        (s2_axis / sum_w) * Eigen::Matrix3d::Identity();
    fit->condition_number = 1.0;
    return;
  }
  if (radius_fixed) {
    const Eigen::Matrix3d N = J.leftCols<3>().transpose() * J.leftCols<3>();
    fit->covariance.topLeftCorner<3, 3>() = s2 * N.inverse();
  } else {
    const Eigen::Matrix4d N = J.transpose() * J;
    fit->covariance = s2 * N.inverse();
  }
  fit->condition_number = ConditionNumber(J.leftCols<3>());
}

// Algebraic sphere through points (selected by mask, may be empty: all).
// Returns false for fewer than 4 points or a rank-deficient system.
bool SolveAlgebraicSphere(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<double>& weights,
                          const std::vector<int>& indices, Eigen::Vector3d* centre,
                          double* radius) {
  const int n = static_cast<int>(indices.size());
  if (n < 4) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double sum_w = 0.0;
  for (int i : indices) {
    mean += Weight(weights, i) * points[i];
    sum_w += Weight(weights, i);
  }
  mean /= sum_w;
  double spread = 0.0;
  for (int i : indices) spread += Weight(weights, i) * (points[i] - mean).squaredNorm();
  const double scale = std::sqrt(spread / sum_w);
  if (!(scale > 0.0)) return false;
  Eigen::MatrixXd A(n, 4);
  Eigen::VectorXd b(n);
  for (int k = 0; k < n; ++k) {
    const int i = indices[k];
    const double sw = std::sqrt(Weight(weights, i));
    const Eigen::Vector3d y = (points[i] - mean) / scale;
    A.row(k) << 2 * sw * y.x(), 2 * sw * y.y(), 2 * sw * y.z(), sw;
    b(k) = sw * y.squaredNorm();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  if (!(s(3) > kRankTolerance * s(0))) return false;
  const Eigen::Vector4d theta = svd.solve(b);
  const Eigen::Vector3d a = theta.head<3>();
  const double r2 = theta(3) + a.squaredNorm();
  if (!(r2 > 0.0)) return false;
  *centre = mean + scale * a;
  *radius = scale * std::sqrt(r2);
  return true;
}

void CheckPoints(const std::vector<Eigen::Vector3d>& points, const char* what) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw InputError(std::string(what) + ": point " + std::to_string(i) +
                       " is not finite");
    }
  }
}

// Finite points, valid weights and at least min_points of them; the messages
// start with `what`.
void CheckSphereInput(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<double>& weights, size_t min_points,
                      const char* what) {
  CheckPoints(points, what);
  CheckWeights(points.size(), weights, what);
  if (points.size() < min_points) {
    throw InputError(std::string(what) + ": need at least " +
                     std::to_string(min_points) + " points, got " +
                     std::to_string(points.size()));
  }
}

// Least squares sphere over the points in `indices` from a start value.
// radius_fixed keeps the radius at its start value. Returns the final cost.
double SolveGeometricSphere(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<double>& weights,
                            const std::vector<int>& indices, bool radius_fixed,
                            Eigen::Vector3d* centre, double* radius, bool* converged) {
  ceres::Problem problem;
  double c[3] = {centre->x(), centre->y(), centre->z()};
  double r[1] = {*radius};
  for (int i : indices) {
    problem.AddResidualBlock(
        SphereResidual::Create(points[i], std::sqrt(Weight(weights, i))), nullptr, c,
        r);
  }
  if (radius_fixed) problem.SetParameterBlockConstant(r);
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(), &problem, &summary);
  *centre = Eigen::Vector3d(c[0], c[1], c[2]);
  *radius = r[0];
  if (converged != nullptr) *converged = Converged(summary);
  return summary.final_cost;
}

// Fixed-radius fit over `indices`; tries the start values described in the
// header when `initial` is empty.
SphereFit FixedRadiusOver(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<double>& weights,
                          const std::vector<int>& indices, double radius_mm,
                          const std::optional<Eigen::Vector3d>& initial) {
  SphereFit fit;
  fit.radius_mm = radius_mm;
  if (radius_mm == 0.0) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    double sum_w = 0.0;
    for (int i : indices) {
      mean += Weight(weights, i) * points[i];
      sum_w += Weight(weights, i);
    }
    fit.centre = mean / sum_w;
    return fit;
  }
  std::vector<Eigen::Vector3d> starts;
  if (initial) {
    starts.push_back(*initial);
  } else {
    Eigen::Vector3d c;
    double r;
    if (SolveAlgebraicSphere(points, weights, indices, &c, &r)) starts.push_back(c);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i : indices) mean += points[i];
    mean /= static_cast<double>(indices.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int i : indices)
      scatter += (points[i] - mean) * (points[i] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    const Eigen::Vector3d normal = eig.eigenvectors().col(0);
    double rho2 = 0.0;
    for (int i : indices) {
      const Eigen::Vector3d d = points[i] - mean;
      rho2 += d.squaredNorm() - std::pow(d.dot(normal), 2);
    }
    rho2 /= static_cast<double>(indices.size());
    const double h = std::sqrt(std::max(radius_mm * radius_mm - rho2, 0.0));
    starts.push_back(mean + h * normal);
    starts.push_back(mean - h * normal);
  }
  double best_cost = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& start : starts) {
    Eigen::Vector3d c = start;
    double r = radius_mm;
    bool converged = false;
    const double cost =
        SolveGeometricSphere(points, weights, indices, true, &c, &r, &converged);
    if (cost < best_cost) {
      best_cost = cost;
      fit.centre = c;
      fit.converged = converged;
    }
  }
  return fit;
}

// Circumcentre of a triangle and its circumradius; false when degenerate.
bool Circumcircle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  const Eigen::Vector3d& c, Eigen::Vector3d* centre, double* radius,
                  Eigen::Vector3d* normal) {
  const Eigen::Vector3d ab = b - a, ac = c - a;
  const Eigen::Vector3d n = ab.cross(ac);
  const double n2 = n.squaredNorm();
  if (!(n2 > 1e-24 * ab.squaredNorm() * ac.squaredNorm()) || n2 == 0.0) return false;
  const Eigen::Vector3d offset =
      (ac.squaredNorm() * n.cross(ab) + ab.squaredNorm() * ac.cross(n)) / (2.0 * n2);
  *centre = a + offset;
  *radius = offset.norm();
  *normal = n / std::sqrt(n2);
  return true;
}

// The start of the robust sphere fit: RANSAC over minimal sets (4 points
// free, 3 points fixed radius; up to two candidate spheres each) scored by the
// least median of squared residuals, and the points within 2.5 robust sigma
// of the best; without any minimal set defining a sphere, the algebraic fit
// of all points and all points.
struct RobustSphereStart {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius_mm = 0.0;
  bool from_minimal_sets = false;
  std::vector<bool> inlier;
};

RobustSphereStart RansacSphere(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<double>& weights,
                               const RobustFitOptions& options) {
  const bool fixed = options.radius_mm.has_value();
  const size_t n = points.size();
  const size_t p = fixed ? 3 : 4;
  // RANSAC with LMedS scoring.
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  double best_score = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_centre = Eigen::Vector3d::Zero();
  double best_radius = fixed ? *options.radius_mm : 0.0;
  std::vector<double> scores(n);
  const auto score_of = [&](const Eigen::Vector3d& c, double r) {
    for (size_t i = 0; i < n; ++i) {
      const double e = (points[i] - c).norm() - r;
      scores[i] = Weight(weights, i) * e * e;
    }
    return Median(scores);
  };
  const auto consider = [&](const Eigen::Vector3d& c, double r) {
    if (!c.allFinite() || !std::isfinite(r)) return;
    const double s = score_of(c, r);
    if (s < best_score) {
      best_score = s;
      best_centre = c;
      best_radius = r;
    }
  };
  std::vector<int> sample(p);
  for (int k = 0; k < options.num_samples; ++k) {
    DrawDistinctSample(&rng, &pick, &sample);
    if (fixed) {
      const double r = *options.radius_mm;
      if (r == 0.0) {
        consider(points[sample[0]], 0.0);
        continue;
      }
      Eigen::Vector3d cc, normal;
      double rho;
      if (!Circumcircle(points[sample[0]], points[sample[1]], points[sample[2]], &cc,
                        &rho, &normal)) {
        continue;
      }
      const double h = std::sqrt(std::max(r * r - rho * rho, 0.0));
      consider(cc + h * normal, r);
      consider(cc - h * normal, r);
    } else {
      Eigen::Vector3d c;
      double r;
      if (SolveAlgebraicSphere(points, {}, sample, &c, &r)) consider(c, r);
    }
  }
  RobustSphereStart start;
  start.inlier.assign(n, true);
  if (std::isfinite(best_score)) {
    const double dof = std::max<double>(1.0, static_cast<double>(n) - p);
    const double sigma0 = std::max(1.4826 * (1.0 + 5.0 / dof) * std::sqrt(best_score),
                                   options.min_scale_mm);
    size_t count = 0;
    for (size_t i = 0; i < n; ++i) {
      const double e = ((points[i] - best_centre).norm() - best_radius) *
                       std::sqrt(Weight(weights, i));
      start.inlier[i] = std::abs(e) <= kLmedsInlierSigma * sigma0;
      count += start.inlier[i] ? 1 : 0;
    }
    if (count < p + 1) start.inlier.assign(n, true);
  } else {
    // No minimal set defined a sphere: start from all points.
    Eigen::Vector3d c;
    double r;
    if (!SolveAlgebraicSphere(points, weights, AllIndices(n), &c, &r)) {
      if (!fixed) {
        throw InputError("robust sphere fit: the points are coplanar or coincident");
      }
    } else {
      best_centre = c;
      best_radius = fixed ? *options.radius_mm : r;
    }
  }
  start.from_minimal_sets = std::isfinite(best_score);
  start.centre = best_centre;
  start.radius_mm = best_radius;
  return start;
}

}  // namespace

void RobustFitOptions::Check() const {
  if (this->radius_mm) {
    const double radius_mm = *this->radius_mm;  // the value, for the message
    CHECK_OPTION("RobustFitOptions", radius_mm,
                 radius_mm >= 0.0 && std::isfinite(radius_mm));
  }
  CHECK_OPTION("RobustFitOptions", num_samples, num_samples >= 1);
  CHECK_OPTION("RobustFitOptions", family_alpha,
               family_alpha > 0.0 && family_alpha < 1.0);
  CHECK_OPTION("RobustFitOptions", min_scale_mm, min_scale_mm > 0.0);
  CHECK_OPTION("RobustFitOptions", max_iterations, max_iterations >= 1);
}

std::vector<double> SphereResiduals(const std::vector<Eigen::Vector3d>& points,
                                    const Eigen::Vector3d& centre, double radius_mm) {
  std::vector<double> e(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    e[i] = (points[i] - centre).norm() - radius_mm;
  return e;
}

SphereFit FitSphereAlgebraic(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<double>& weights) {
  CheckSphereInput(points, weights, 4, "algebraic sphere fit");
  SphereFit fit;
  if (!SolveAlgebraicSphere(points, weights, AllIndices(points.size()), &fit.centre,
                            &fit.radius_mm)) {
    throw InputError("algebraic sphere fit: the " + std::to_string(points.size()) +
                     " points are coplanar or coincident; no sphere is defined");
  }
  FinishSphereFit(points, weights, false, &fit);
  return fit;
}

SphereFit FitSphereGeometric(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<double>& weights,
                             const std::optional<Eigen::Vector4d>& initial) {
  CheckSphereInput(points, weights, 4, "geometric sphere fit");
  SphereFit fit;
  if (initial) {
    fit.centre = initial->head<3>();
    fit.radius_mm = (*initial)(3);
  } else {
    fit = FitSphereAlgebraic(points, weights);
  }
  SolveGeometricSphere(points, weights, AllIndices(points.size()), false, &fit.centre,
                       &fit.radius_mm, &fit.converged);
  fit.inlier.clear();
  FinishSphereFit(points, weights, false, &fit);
  return fit;
}

SphereFit FitSphereFixedRadius(const std::vector<Eigen::Vector3d>& points,
                               double radius_mm, const std::vector<double>& weights,
                               const std::optional<Eigen::Vector3d>& initial_centre) {
  CheckPoints(points, "fixed-radius sphere fit");
  CheckWeights(points.size(), weights, "fixed-radius sphere fit");
  if (!(radius_mm >= 0.0 && std::isfinite(radius_mm))) {
    throw InputError("fixed-radius sphere fit: radius must be finite and >= 0");
  }
  const size_t min_points = radius_mm > 0 ? 3 : 1;
  if (points.size() < min_points) {
    throw InputError("fixed-radius sphere fit: need at least " +
                     std::to_string(min_points) + " points, got " +
                     std::to_string(points.size()));
  }
  SphereFit fit = FixedRadiusOver(points, weights, AllIndices(points.size()), radius_mm,
                                  initial_centre);
  FinishSphereFit(points, weights, true, &fit);
  return fit;
}

SphereFit FitSphereRobust(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<double>& weights,
                          const RobustFitOptions& options) {
  options.Check();
  const bool fixed = options.radius_mm.has_value();
  const size_t p = fixed ? 3 : 4;
  CheckSphereInput(points, weights, p, "robust sphere fit");
  const RobustSphereStart ransac = RansacSphere(points, weights, options);
  std::vector<bool> inlier = ransac.inlier;
  SphereFit fit;
  fit.centre = ransac.centre;
  fit.radius_mm = ransac.radius_mm;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const std::vector<int> idx = MaskIndices(inlier);
    if (fixed) {
      const std::optional<Eigen::Vector3d> start =
          ransac.from_minimal_sets ? std::optional<Eigen::Vector3d>(fit.centre)
                                   : std::nullopt;
      SphereFit f = FixedRadiusOver(points, weights, idx, *options.radius_mm, start);
      fit.centre = f.centre;
      fit.converged = f.converged;
    } else {
      SolveGeometricSphere(points, weights, idx, false, &fit.centre, &fit.radius_mm,
                           &fit.converged);
    }
    if (iteration + 1 >= options.max_iterations) break;
    const std::vector<double> e = SphereResiduals(points, fit.centre, fit.radius_mm);
    const int dof = fixed && *options.radius_mm == 0.0 ? 3 : 1;
    const OutlierTestResult test =
        BonferroniOutlierTest(e, weights, dof, options.family_alpha,
                              options.min_scale_mm, {}, static_cast<int>(p));
    if (MaskIndices(test.inlier).size() < p) break;
    if (test.inlier == inlier) break;
    inlier = test.inlier;
  }
  fit.inlier = inlier;
  FinishSphereFit(points, weights, fixed, &fit);
  return fit;
}

}  // namespace retrotrack
