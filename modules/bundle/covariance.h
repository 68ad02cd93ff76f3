// The covariance of the network adjustment's solution (adjust.h): per camera
// the 6x6 covariance of its pose and that of its intrinsics, and the joint
// covariance of all camera poses (the cross terms that what is computed
// from several cameras, such as their alignment onto another network, needs).
//
// ceres::Covariance on the adjustment's own problem (adjust_problem.h) at the
// solution: the inverse of J^T J over every free block, the object's poses
// per frame included (their uncertainty is in the cameras' one), evaluated
// with the Huber loss's weights. The observations' sigmas set the scale;
// by default it is corrected by the a posteriori variance factor s0^2 (the
// used observations' sum of squared normalised residuals over the
// redundancy), so that sigma_px need only be right relative to each other.
// The world is the adjustment's: the world camera's pose is held, so its
// covariance is zero and the others' are relative to it. Quantities that do
// not depend on the choice of world (relative poses, residuals after a rigid
// alignment) come out right from the joint covariance whatever camera holds
// the world.
//
// Usage:
//   AdjustNetwork(options, &problem, &summary);
//   NetworkCovariance covariance;
//   std::string error;
//   if (EstimateNetworkCovariance(options, problem, CovarianceOptions(),
//                                 &covariance, &error))
//     covariance.cameras[c].pose, .IntrinsicsSigma(), covariance.poses
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/bundle/adjust.h"

namespace retrotrack {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using IntrinsicsMatrix = Eigen::Matrix<double, Camera::kNumParams, Camera::kNumParams>;

struct CameraCovariance {
  // Of T_camera_world's block [angle-axis (rad), translation (mm)]
  // (reprojection.h); zero for a held pose.
  Matrix6d pose = Matrix6d::Zero();
  // Of Camera::Params; zero rows and columns for held parameters.
  IntrinsicsMatrix intrinsics = IntrinsicsMatrix::Zero();

  // Standard deviations in Camera::Params order (0 for held ones).
  std::array<double, Camera::kNumParams> IntrinsicsSigma() const;
  // Correlation coefficients (0 off the diagonal of a held parameter).
  IntrinsicsMatrix IntrinsicsCorrelation() const;
};

struct NetworkCovariance {
  std::vector<CameraCovariance> cameras;  // the problem's camera order
  // 6 rows and columns per camera (its pose block), in camera order.
  Eigen::MatrixXd poses;
  double variance_factor = 1;  // s0^2, applied when asked for
  long long redundancy = 0;    // residuals minus free parameters
};

struct CovarianceOptions {
  bool scale_by_variance_factor = true;
};

// False (with *error saying why, e.g. a rank-deficient problem) when Ceres
// cannot invert the problem. problem is as AdjustNetwork left it.
bool EstimateNetworkCovariance(const AdjustOptions& adjust,
                               const NetworkProblem& problem,
                               const CovarianceOptions& options,
                               NetworkCovariance* covariance, std::string* error);

// The covariance of a camera's centre in world, C = -R^T t, from that of its
// pose block (first order).
Eigen::Matrix3d CentreCovariance(const Rigid3d& T_camera_world,
                                 const Matrix6d& pose_covariance);

}  // namespace retrotrack
