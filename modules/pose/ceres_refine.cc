// RefinePose with PoseSolver::kCeres: the same problem as refine.cc's
// hand-written Levenberg-Marquardt, posed to Ceres with automatic
// derivatives through the camera model's templated projection
// (modules/core/camera.h). The unknown is the left update (w, dt) of the
// starting pose, so the solution and its covariance are in refine.h's
// convention. The reprojection cost functor lives here, in one translation
// unit, as Ceres templates compile slowly.
#include "modules/pose/ceres_refine.h"

#include <cmath>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "modules/core/check.h"
#include "modules/pose/ceres_options.h"

namespace retrotrack {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// The reprojection error of one target, in sigmas, as a function of the
// left update delta = (w, dt) of the pose T0:
//   X_world = exp(w) (R0 p + t0) + dt,  X_camera = T_camera_world X_world.
struct ReprojectionResidual {
  ReprojectionResidual(const Eigen::Vector3d& p_world0, const Rigid3d& T_camera_world,
                       const Camera& camera, const Eigen::Vector2d& uv, double sigma)
      : p_world0_(p_world0),
        R_cw_(T_camera_world.RotationMatrix()),
        t_cw_(T_camera_world.translation),
        params_(camera.Params()),
        num_distortion_(camera.num_distortion),
        uv_(uv),
        inverse_sigma_(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* delta, T* residual) const {
    const T p0[3] = {T(p_world0_.x()), T(p_world0_.y()), T(p_world0_.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(delta, p0, p);
    T X_world[3];
    for (int i = 0; i < 3; ++i) X_world[i] = p[i] + delta[3 + i];
    T X[3];
    for (int i = 0; i < 3; ++i) {
      X[i] = T(t_cw_[i]);
      for (int j = 0; j < 3; ++j) X[i] += T(R_cw_(i, j)) * X_world[j];
    }
    T params[Camera::kNumParams];
    for (int i = 0; i < Camera::kNumParams; ++i) params[i] = T(params_[i]);
    T uv[2];
    if (!OpenCVProject(params, num_distortion_, X, uv)) return false;  // behind
    residual[0] = (uv[0] - T(uv_.x())) * T(inverse_sigma_);
    residual[1] = (uv[1] - T(uv_.y())) * T(inverse_sigma_);
    return true;
  }

  const Eigen::Vector3d p_world0_;
  const Eigen::Matrix3d R_cw_;
  const Eigen::Vector3d t_cw_;
  const std::array<double, Camera::kNumParams> params_;
  const int num_distortion_;
  const Eigen::Vector2d uv_;
  const double inverse_sigma_;
};

ceres::LossFunction* MakeLoss(const PoseRefineOptions& options) {
  switch (options.loss) {
    case PoseLoss::kHuber:
      return new ceres::HuberLoss(options.huber_sigmas);
    case PoseLoss::kCauchy:
      return new ceres::CauchyLoss(options.cauchy_sigmas);
    case PoseLoss::kLeastSquares:
    default:
      return nullptr;
  }
}

// The problem about the pose T0, its unknown delta.
void BuildProblem(const std::vector<PoseView>& views, const PoseRefineOptions& options,
                  const Rigid3d& T0, double* delta, ceres::Problem* problem) {
  for (const PoseView& view : views) {
    for (int k = 0; k < view.size(); ++k) {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 6>(
          new ReprojectionResidual(T0 * view.xyz_object[k], view.T_camera_world,
                                   *view.camera, view.uv_px[k], view.sigma_px[k]));
      problem->AddResidualBlock(cost, MakeLoss(options), delta);
    }
  }
}

// Image residuals (px) at the pose: their rms and largest.
bool ImageResiduals(const std::vector<PoseView>& views, const Rigid3d& T, double* rms,
                    double* max, int* n) {
  double sum = 0, largest = 0;
  *n = 0;
  for (const PoseView& view : views) {
    for (int k = 0; k < view.size(); ++k) {
      Eigen::Vector2d uv;
      if (!view.camera->Project(view.T_camera_world * (T * view.xyz_object[k]), &uv)) {
        return false;
      }
      const double d2 = (uv - view.uv_px[k]).squaredNorm();
      sum += d2;
      largest = std::max(largest, d2);
      ++*n;
    }
  }
  *rms = *n > 0 ? std::sqrt(sum / *n) : 0.0;
  *max = std::sqrt(largest);
  return true;
}

}  // namespace

bool RefinePoseCeres(const std::vector<PoseView>& views,
                     const PoseRefineOptions& options, Rigid3d* T_world_object,
                     PoseSummary* summary) {
  THROW_CHECK(T_world_object != nullptr);
  int n = 0;
  for (const PoseView& view : views) {
    THROW_CHECK(view.camera != nullptr);
    THROW_CHECK_EQ(view.xyz_object.size(), view.uv_px.size());
    THROW_CHECK_EQ(view.sigma_px.size(), view.uv_px.size());
    n += view.size();
  }
  if (n < options.min_observations) return false;
  double delta[6] = {0, 0, 0, 0, 0, 0};
  ceres::Problem problem;
  BuildProblem(views, options, *T_world_object, delta, &problem);
  // To the precision of the hand-written solver (its step tolerance).
  const ceres::Solver::Options solver = PreciseSolverOptions(
      ceres::DENSE_QR, options.max_iterations, options.step_tolerance);
  ceres::Solver::Summary result;
  ceres::Solve(solver, &problem, &result);
  if (!result.IsSolutionUsable()) return false;
  for (double d : delta) {
    if (!std::isfinite(d)) return false;
  }
  const Eigen::Vector3d w(delta[0], delta[1], delta[2]);
  const double angle = w.norm();
  const Eigen::Matrix3d dR =
      angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                : Eigen::Matrix3d::Identity();
  const Rigid3d T = Rigid3d::FromRotationTranslation(
      dR * T_world_object->RotationMatrix(),
      dR * T_world_object->translation + Eigen::Vector3d(delta[3], delta[4], delta[5]));
  PoseSummary s;
  s.converged = result.termination_type == ceres::CONVERGENCE;
  s.iterations = static_cast<int>(result.iterations.size());
  s.initial_cost = result.initial_cost;
  s.final_cost = result.final_cost;
  if (!ImageResiduals(views, T, &s.rms_px, &s.max_px, &s.observations)) return false;
  if (options.compute_covariance) {
    // About the solution: the update there is the left update of refine.h.
    double zero[6] = {0, 0, 0, 0, 0, 0};
    ceres::Problem at_solution;
    BuildProblem(views, options, T, zero, &at_solution);
    ceres::Covariance::Options covariance_options;
    ceres::Covariance covariance(covariance_options);
    const std::vector<std::pair<const double*, const double*>> blocks = {{zero, zero}};
    if (covariance.Compute(blocks, &at_solution)) {
      Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
      covariance.GetCovarianceBlock(zero, zero, c.data());
      s.covariance = c;
    }
  }
  *T_world_object = T;
  if (summary != nullptr) *summary = s;
  return true;
}

}  // namespace retrotrack
