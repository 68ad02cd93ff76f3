// Pivot fits (pivot_fit.h): the linear r = 0 solution, the nonlinear
// sphere contact and the robust variants.
#include "modules/tcp/pivot_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include "modules/core/errors.h"
#include "modules/tcp/fit_common.h"
#include "modules/tcp/robust_stats.h"

namespace retrotrack {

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
  const int used = CountInliersOrAll(T_world_tool.size(), &fit->inlier);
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
    const RadialResidual r = RadialResidualOf(
        T_world_tool[i] * fit->tip_tool - fit->pivot_world, fit->radius_mm);
    sum_we2 += w * r.e * r.e;
    sum_w += w;
    const Eigen::Vector3d& u = r.u;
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
      DrawDistinctSample(&rng, &pick, &sample);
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
          std::max(std::sqrt(best_score / kChiSquare3Median) * (1.0 + 5.0 / dof_left),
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
