// The Ceres cost functors of the TCP module live in this one translation
// unit (templates compile slowly).
#include "modules/tcp/sphere_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include "modules/core/errors.h"
#include "modules/tcp/robust_stats.h"

namespace retrotrack {

namespace {

// Below this ratio of the smallest to the largest singular value a linear
// system is treated as rank deficient.
constexpr double kRankTolerance = 1e-10;
// RANSAC inlier band after LMedS, in robust sigma (Rousseeuw and Leroy).
constexpr double kLmedsInlierSigma = 2.5;

double Weight(const std::vector<double>& weights, size_t i) {
  return weights.empty() ? 1.0 : weights[i];
}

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

// e = sqrt(w) (|R t + p - q| - r): a tool tip t touching a sphere (q, r).
struct PivotSphereResidual {
  PivotSphereResidual(const Eigen::Matrix3d& R, const Eigen::Vector3d& p,
                      double sqrt_weight)
      : R_(R), p_(p), sqrt_weight_(sqrt_weight) {}

  template <typename T>
  bool operator()(const T* tip, const T* pivot, const T* radius, T* residual) const {
    T v[3];
    for (int k = 0; k < 3; ++k) {
      v[k] = T(R_(k, 0)) * tip[0] + T(R_(k, 1)) * tip[1] + T(R_(k, 2)) * tip[2] +
             T(p_[k]) - pivot[k];
    }
    residual[0] = T(sqrt_weight_) *
                  (ceres::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - radius[0]);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Matrix3d& R, const Eigen::Vector3d& p,
                                     double sqrt_weight) {
    return new ceres::AutoDiffCostFunction<PivotSphereResidual, 1, 3, 3, 1>(
        new PivotSphereResidual(R, p, sqrt_weight));
  }

 private:
  const Eigen::Matrix3d R_;
  const Eigen::Vector3d p_;
  const double sqrt_weight_;
};

ceres::Solver::Options SolverOptions() {
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-15;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  options.num_threads = 1;
  return options;
}

bool Converged(const ceres::Solver::Summary& summary) {
  return summary.termination_type == ceres::CONVERGENCE ||
         (summary.termination_type == ceres::NO_CONVERGENCE &&
          summary.final_cost < 1e-20);
}

double ConditionNumber(const Eigen::MatrixXd& J) {
  if (J.rows() < J.cols()) return std::numeric_limits<double>::infinity();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  const Eigen::VectorXd& s = svd.singularValues();
  if (s.size() == 0 || s(s.size() - 1) <= 0.0)
    return std::numeric_limits<double>::infinity();
  return s(0) / s(s.size() - 1);
}

// Fills residual statistics and covariance of a sphere fit over the inliers.
void FinishSphereFit(const std::vector<Eigen::Vector3d>& points,
                     const std::vector<double>& weights, bool radius_fixed,
                     SphereFit* fit) {
  const int n = static_cast<int>(points.size());
  if (fit->inlier.size() != points.size()) fit->inlier.assign(n, true);
  int used = 0;
  for (int i = 0; i < n; ++i) used += fit->inlier[i] ? 1 : 0;
  fit->num_points = used;
  const int p = radius_fixed ? 3 : 4;
  Eigen::MatrixXd J(used, 4);
  double sum_we2 = 0.0, sum_w = 0.0;
  int row = 0;
  for (int i = 0; i < n; ++i) {
    if (!fit->inlier[i]) continue;
    const double w = Weight(weights, i);
    const Eigen::Vector3d d = points[i] - fit->centre;
    const double dist = d.norm();
    const double e = dist - fit->radius_mm;
    sum_we2 += w * e * e;
    sum_w += w;
    const Eigen::Vector3d u =
        dist > 0 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d::Zero();
    J.row(row).head<3>() = -std::sqrt(w) * u.transpose();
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

std::vector<int> AllIndices(size_t n) {
  std::vector<int> idx(n);
  for (size_t i = 0; i < n; ++i) idx[i] = static_cast<int>(i);
  return idx;
}

std::vector<int> MaskIndices(const std::vector<bool>& mask) {
  std::vector<int> idx;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i]) idx.push_back(static_cast<int>(i));
  }
  return idx;
}

void CheckWeights(size_t n, const std::vector<double>& weights, const char* what) {
  if (!weights.empty() && weights.size() != n) {
    throw InputError(std::string(what) + ": " + std::to_string(weights.size()) +
                     " weights for " + std::to_string(n) + " points");
  }
  for (double w : weights) {
    if (!(w > 0.0 && std::isfinite(w))) {
      throw InputError(std::string(what) + ": weights must be positive and finite");
    }
  }
}

void CheckPoints(const std::vector<Eigen::Vector3d>& points, const char* what) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw InputError(std::string(what) + ": point " + std::to_string(i) +
                       " is not finite");
    }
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

}  // namespace

void RobustFitOptions::Check() const {
  if (radius_mm && !(*radius_mm >= 0.0 && std::isfinite(*radius_mm))) {
    throw UsageError("robust fit: radius must be finite and >= 0");
  }
  if (num_samples < 1) throw UsageError("robust fit: num_samples must be >= 1");
  if (!(family_alpha > 0.0 && family_alpha < 1.0)) {
    throw UsageError("robust fit: family_alpha must be in (0, 1)");
  }
  if (!(min_scale_mm > 0.0)) throw UsageError("robust fit: min_scale_mm must be > 0");
  if (max_iterations < 1) throw UsageError("robust fit: max_iterations must be >= 1");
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
  CheckPoints(points, "algebraic sphere fit");
  CheckWeights(points.size(), weights, "algebraic sphere fit");
  if (points.size() < 4) {
    throw InputError("algebraic sphere fit: need at least 4 points, got " +
                     std::to_string(points.size()));
  }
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
  CheckPoints(points, "geometric sphere fit");
  CheckWeights(points.size(), weights, "geometric sphere fit");
  if (points.size() < 4) {
    throw InputError("geometric sphere fit: need at least 4 points, got " +
                     std::to_string(points.size()));
  }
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
  CheckPoints(points, "robust sphere fit");
  CheckWeights(points.size(), weights, "robust sphere fit");
  const bool fixed = options.radius_mm.has_value();
  const size_t n = points.size();
  const size_t p = fixed ? 3 : 4;
  if (n < p) {
    throw InputError("robust sphere fit: need at least " + std::to_string(p) +
                     " points, got " + std::to_string(n));
  }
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
    for (size_t j = 0; j < p; ++j) {
      bool fresh;
      do {
        sample[j] = static_cast<int>(pick(rng));
        fresh = true;
        for (size_t m = 0; m < j; ++m) fresh = fresh && sample[m] != sample[j];
      } while (!fresh);
    }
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
  std::vector<bool> inlier(n, true);
  if (std::isfinite(best_score)) {
    const double dof = std::max<double>(1.0, static_cast<double>(n) - p);
    const double sigma0 = std::max(1.4826 * (1.0 + 5.0 / dof) * std::sqrt(best_score),
                                   options.min_scale_mm);
    size_t count = 0;
    for (size_t i = 0; i < n; ++i) {
      const double e = ((points[i] - best_centre).norm() - best_radius) *
                       std::sqrt(Weight(weights, i));
      inlier[i] = std::abs(e) <= kLmedsInlierSigma * sigma0;
      count += inlier[i] ? 1 : 0;
    }
    if (count < p + 1) inlier.assign(n, true);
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

  SphereFit fit;
  fit.centre = best_centre;
  fit.radius_mm = best_radius;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const std::vector<int> idx = MaskIndices(inlier);
    if (fixed) {
      const std::optional<Eigen::Vector3d> start =
          std::isfinite(best_score) ? std::optional<Eigen::Vector3d>(fit.centre)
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

std::vector<double> PivotResiduals(const std::vector<Rigid3d>& T_world_tool,
                                   const Eigen::Vector3d& tip_tool,
                                   const Eigen::Vector3d& pivot_world,
                                   double radius_mm) {
  std::vector<double> e(T_world_tool.size());
  for (size_t i = 0; i < T_world_tool.size(); ++i) {
    e[i] = (T_world_tool[i] * tip_tool - pivot_world).norm() - radius_mm;
  }
  return e;
}

namespace {

// Linear pivot over the poses in `indices`; false when rank deficient.
bool SolveLinearPivot(const std::vector<Rigid3d>& T_world_tool,
                      const std::vector<double>& weights,
                      const std::vector<int>& indices, Eigen::Vector3d* tip,
                      Eigen::Vector3d* pivot,
                      Eigen::Matrix<double, 6, 6>* normal_inverse, double* condition) {
  const int n = static_cast<int>(indices.size());
  if (n < 3) return false;
  Eigen::MatrixXd A(3 * n, 6);
  Eigen::VectorXd b(3 * n);
  for (int k = 0; k < n; ++k) {
    const int i = indices[k];
    const double sw = std::sqrt(Weight(weights, i));
    A.block<3, 3>(3 * k, 0) = sw * T_world_tool[i].RotationMatrix();
    A.block<3, 3>(3 * k, 3) = -sw * Eigen::Matrix3d::Identity();
    b.segment<3>(3 * k) = -sw * T_world_tool[i].translation;
  }
  // The exact least-squares solution by column-pivoting QR; the singular
  // values only judge the rank.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  const Eigen::VectorXd& s = svd.singularValues();
  if (!(s(5) > kRankTolerance * s(0))) return false;
  const Eigen::Matrix<double, 6, 1> x = A.colPivHouseholderQr().solve(b);
  *tip = x.head<3>();
  *pivot = x.tail<3>();
  if (normal_inverse != nullptr) *normal_inverse = (A.transpose() * A).inverse();
  if (condition != nullptr) *condition = s(0) / s(5);
  return true;
}

void FinishPivotFit(const std::vector<Rigid3d>& T_world_tool,
                    const std::vector<double>& weights, bool fit_radius,
                    PivotFit* fit) {
  const int n = static_cast<int>(T_world_tool.size());
  if (fit->inlier.size() != T_world_tool.size()) fit->inlier.assign(n, true);
  int used = 0;
  for (int i = 0; i < n; ++i) used += fit->inlier[i] ? 1 : 0;
  fit->num_poses = used;
  double sum_we2 = 0.0, sum_w = 0.0;
  fit->covariance.setZero();
  if (fit->radius_mm == 0.0) {
    Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
    for (int i = 0; i < n; ++i) {
      if (!fit->inlier[i]) continue;
      const double w = Weight(weights, i);
      const Eigen::Vector3d e = T_world_tool[i] * fit->tip_tool - fit->pivot_world;
      sum_we2 += w * e.squaredNorm();
      sum_w += w;
      Eigen::Matrix<double, 3, 6> Ji;
      Ji << T_world_tool[i].RotationMatrix(), -Eigen::Matrix3d::Identity();
      N += w * Ji.transpose() * Ji;
    }
    fit->rms_mm = sum_w > 0 ? std::sqrt(sum_we2 / sum_w) : 0.0;
    fit->rms_per_axis_mm = sum_w > 0 ? std::sqrt(sum_we2 / (3 * sum_w)) : 0.0;
    const double s2 = 3 * used > 6 ? sum_we2 / (3 * used - 6) : 0.0;
    fit->covariance.topLeftCorner<6, 6>() = s2 * N.inverse();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(N);
    const auto ev = eig.eigenvalues();
    fit->condition_number =
        ev(0) > 0 ? std::sqrt(ev(5) / ev(0)) : std::numeric_limits<double>::infinity();
    return;
  }
  const int p = fit_radius ? 7 : 6;
  Eigen::MatrixXd J(used, 7);
  int row = 0;
  for (int i = 0; i < n; ++i) {
    if (!fit->inlier[i]) continue;
    const double w = Weight(weights, i);
    const Eigen::Vector3d v = T_world_tool[i] * fit->tip_tool - fit->pivot_world;
    const double dist = v.norm();
    const double e = dist - fit->radius_mm;
    sum_we2 += w * e * e;
    sum_w += w;
    const Eigen::Vector3d u =
        dist > 0 ? Eigen::Vector3d(v / dist) : Eigen::Vector3d::Zero();
    const double sw = std::sqrt(w);
    J.row(row).segment<3>(0) = sw * u.transpose() * T_world_tool[i].RotationMatrix();
    J.row(row).segment<3>(3) = -sw * u.transpose();
    J(row, 6) = -sw;
    ++row;
  }
  fit->rms_mm = sum_w > 0 ? std::sqrt(sum_we2 / sum_w) : 0.0;
  fit->rms_per_axis_mm = 0.0;
  const double s2 = used > p ? sum_we2 / (used - p) : 0.0;
  if (fit_radius) {
    fit->covariance = s2 * (J.transpose() * J).inverse();
  } else {
    const Eigen::MatrixXd J6 = J.leftCols<6>();
    fit->covariance.topLeftCorner<6, 6>() = s2 * (J6.transpose() * J6).inverse();
  }
  fit->condition_number = ConditionNumber(J.leftCols<6>());
}

// Nonlinear pivot over `indices` from the fit's current values.
void SolvePivotSphere(const std::vector<Rigid3d>& T_world_tool,
                      const std::vector<double>& weights,
                      const std::vector<int>& indices, bool fit_radius, PivotFit* fit) {
  ceres::Problem problem;
  double t[3] = {fit->tip_tool.x(), fit->tip_tool.y(), fit->tip_tool.z()};
  double q[3] = {fit->pivot_world.x(), fit->pivot_world.y(), fit->pivot_world.z()};
  double r[1] = {fit->radius_mm};
  for (int i : indices) {
    problem.AddResidualBlock(
        PivotSphereResidual::Create(T_world_tool[i].RotationMatrix(),
                                    T_world_tool[i].translation,
                                    std::sqrt(Weight(weights, i))),
        nullptr, t, q, r);
  }
  if (!fit_radius) problem.SetParameterBlockConstant(r);
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(), &problem, &summary);
  fit->tip_tool = Eigen::Vector3d(t[0], t[1], t[2]);
  fit->pivot_world = Eigen::Vector3d(q[0], q[1], q[2]);
  fit->radius_mm = r[0];
  fit->converged = Converged(summary);
}

void CheckPoses(const std::vector<Rigid3d>& T_world_tool, const char* what) {
  for (size_t i = 0; i < T_world_tool.size(); ++i) {
    if (!T_world_tool[i].translation.allFinite() ||
        !T_world_tool[i].rotation.coeffs().allFinite()) {
      throw InputError(std::string(what) + ": pose " + std::to_string(i) +
                       " is not finite");
    }
  }
}

PivotFit PivotOver(const std::vector<Rigid3d>& T_world_tool,
                   const PivotFitOptions& options, const std::vector<double>& weights,
                   const std::vector<int>& indices) {
  PivotFit fit;
  fit.radius_mm = options.radius_mm;
  const bool have_start = options.initial_tip_tool && options.initial_pivot_world;
  if (options.radius_mm == 0.0 || !have_start) {
    if (!SolveLinearPivot(T_world_tool, weights, indices, &fit.tip_tool,
                          &fit.pivot_world, nullptr, nullptr)) {
      throw InputError("pivot fit: the " + std::to_string(indices.size()) +
                       " poses do not rotate enough to determine tip and pivot "
                       "(rank < 6); rotate the tool about more than one axis");
    }
  }
  if (options.radius_mm > 0.0) {
    if (have_start) {
      fit.tip_tool = *options.initial_tip_tool;
      fit.pivot_world = *options.initial_pivot_world;
    }
    SolvePivotSphere(T_world_tool, weights, indices, options.fit_radius, &fit);
  }
  return fit;
}

}  // namespace

PivotFit FitPivot(const std::vector<Rigid3d>& T_world_tool,
                  const PivotFitOptions& options, const std::vector<double>& weights) {
  CheckPoses(T_world_tool, "pivot fit");
  CheckWeights(T_world_tool.size(), weights, "pivot fit");
  if (!(options.radius_mm >= 0.0 && std::isfinite(options.radius_mm))) {
    throw InputError("pivot fit: radius must be finite and >= 0");
  }
  if (options.fit_radius && options.radius_mm <= 0.0) {
    throw InputError("pivot fit: fitting the radius needs a positive starting radius");
  }
  const size_t min_poses = options.radius_mm > 0 ? 7 : 3;
  if (T_world_tool.size() < min_poses) {
    throw InputError("pivot fit: need at least " + std::to_string(min_poses) +
                     " poses, got " + std::to_string(T_world_tool.size()));
  }
  PivotFit fit =
      PivotOver(T_world_tool, options, weights, AllIndices(T_world_tool.size()));
  FinishPivotFit(T_world_tool, weights, options.fit_radius, &fit);
  return fit;
}

PivotFit FitPivotRobust(const std::vector<Rigid3d>& T_world_tool,
                        const PivotFitOptions& pivot_options,
                        const std::vector<double>& weights,
                        const RobustFitOptions& options) {
  options.Check();
  CheckPoses(T_world_tool, "robust pivot fit");
  CheckWeights(T_world_tool.size(), weights, "robust pivot fit");
  const size_t n = T_world_tool.size();
  const size_t min_poses = pivot_options.radius_mm > 0 ? 7 : 3;
  if (n < min_poses + 1) {
    throw InputError("robust pivot fit: need at least " +
                     std::to_string(min_poses + 1) + " poses, got " +
                     std::to_string(n));
  }
  std::vector<bool> inlier(n, true);
  PivotFitOptions current = pivot_options;
  const int dof = pivot_options.radius_mm == 0.0 ? 3 : 1;
  if (pivot_options.radius_mm == 0.0) {
    std::mt19937_64 rng(options.seed);
    std::uniform_int_distribution<size_t> pick(0, n - 1);
    double best_score = std::numeric_limits<double>::infinity();
    Eigen::Vector3d best_tip = Eigen::Vector3d::Zero();
    Eigen::Vector3d best_pivot = Eigen::Vector3d::Zero();
    std::vector<double> scores(n);
    for (int k = 0; k < options.num_samples; ++k) {
      std::vector<int> sample(3);
      for (int j = 0; j < 3; ++j) {
        bool fresh;
        do {
          sample[j] = static_cast<int>(pick(rng));
          fresh = true;
          for (int m = 0; m < j; ++m) fresh = fresh && sample[m] != sample[j];
        } while (!fresh);
      }
      Eigen::Vector3d tip, pivot;
      if (!SolveLinearPivot(T_world_tool, {}, sample, &tip, &pivot, nullptr, nullptr)) {
        continue;
      }
      for (size_t i = 0; i < n; ++i) {
        scores[i] = Weight(weights, i) * (T_world_tool[i] * tip - pivot).squaredNorm();
      }
      const double s = Median(scores);
      if (s < best_score) {
        best_score = s;
        best_tip = tip;
        best_pivot = pivot;
      }
    }
    if (std::isfinite(best_score)) {
      // Per-axis sigma from the median of chi-square(3), inflated for small n.
      const double dof_left = std::max<double>(1.0, 3.0 * n - 6.0);
      const double sigma0 =
          std::max(std::sqrt(best_score / 2.365973884375338) * (1.0 + 5.0 / dof_left),
                   options.min_scale_mm);
      const double bound = sigma0 * std::sqrt(ChiSquareUpperQuantile(3, 0.0124));
      size_t count = 0;
      for (size_t i = 0; i < n; ++i) {
        const double e = (T_world_tool[i] * best_tip - best_pivot).norm() *
                         std::sqrt(Weight(weights, i));
        inlier[i] = e <= bound;
        count += inlier[i] ? 1 : 0;
      }
      if (count < min_poses + 1) inlier.assign(n, true);
    }
  }
  PivotFit fit;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const std::vector<int> idx = MaskIndices(inlier);
    fit = PivotOver(T_world_tool, current, weights, idx);
    if (pivot_options.radius_mm > 0.0) {
      current.initial_tip_tool = fit.tip_tool;
      current.initial_pivot_world = fit.pivot_world;
      if (pivot_options.fit_radius) current.radius_mm = fit.radius_mm;
    }
    if (iteration + 1 >= options.max_iterations) break;
    std::vector<double> e =
        PivotResiduals(T_world_tool, fit.tip_tool, fit.pivot_world, fit.radius_mm);
    const OutlierTestResult test = BonferroniOutlierTest(
        e, weights, dof, options.family_alpha, options.min_scale_mm, {},
        pivot_options.fit_radius ? 7 : 6);
    if (MaskIndices(test.inlier).size() < min_poses + 1) break;
    if (test.inlier == inlier) break;
    inlier = test.inlier;
  }
  fit.inlier = inlier;
  FinishPivotFit(T_world_tool, weights, pivot_options.fit_radius, &fit);
  return fit;
}

}  // namespace retrotrack
