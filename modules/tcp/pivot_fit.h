// Pivot fits: the tip of a tool touching a fixed point or sphere, from the
// tool's poses.
//
// A pivot fit is a sphere fit of a point rigidly attached to a moving tool:
// the tip t (tool frame) of poses T_world_tool_i = (R_i, p_i) lies on a sphere
// of radius r about a fixed point q in world, |R_i t + p_i - q| = r. With
// r = 0 this is classic pivot calibration, the linear least-squares problem
// [R_i  -I] (t, q) = -p_i, solved exactly (QR, no iteration).
//
// Fits return the first-order covariance of the estimated parameters as the
// sphere fits do (sphere_fit.h), and throw InputError for too few poses or
// fewer than 3 distinct rotations.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "modules/core/rigid.h"
#include "modules/tcp/sphere_fit.h"

namespace retrotrack {

struct PivotFit {
  Eigen::Vector3d tip_tool = Eigen::Vector3d::Zero();     // t, tool frame
  Eigen::Vector3d pivot_world = Eigen::Vector3d::Zero();  // q, world frame
  double radius_mm = 0.0;
  // RMS of the residual lengths: r = 0, |R_i t + p_i - q|; r > 0, the radial
  // residuals |R_i t + p_i - q| - r.
  double rms_mm = 0.0;
  // r = 0 only: sqrt(sum |e_i|^2 / (3 n)), the RMS of the 3n linear residuals
  // (the "residual error" of common pivot-calibration code).
  double rms_per_axis_mm = 0.0;
  // Covariance of (t, q) and, when fitted, r: 7 x 7, mm^2.
  Eigen::Matrix<double, 7, 7> covariance = Eigen::Matrix<double, 7, 7>::Zero();
  double condition_number = 0.0;  // of sqrt(W) J with respect to (t, q)
  int num_poses = 0;
  std::vector<bool> inlier;
  bool converged = true;
};

struct PivotFitOptions {
  double radius_mm = 0.0;   // 0: tip in a divot; > 0: tip touching a fixed sphere
  bool fit_radius = false;  // estimate r too (needs r > 0 as the starting value)
  std::optional<Eigen::Vector3d> initial_tip_tool;
  std::optional<Eigen::Vector3d> initial_pivot_world;
};

// Least squares pivot fit (see the header comment). r = 0: exact linear
// solution. r > 0: Levenberg-Marquardt from the r = 0 solution or the given
// starting values.
PivotFit FitPivot(const std::vector<Rigid3d>& T_world_tool,
                  const PivotFitOptions& options,
                  const std::vector<double>& weights = {});

// Robust pivot fit. r = 0: RANSAC over minimal sets of three poses scored by
// the least median of squared residual lengths, then the Bonferroni test with
// 3 dof on the residual vectors. r > 0: least squares from all poses, then
// the test on radial residuals (1 dof). Refits until the inliers are stable.
PivotFit FitPivotRobust(const std::vector<Rigid3d>& T_world_tool,
                        const PivotFitOptions& pivot_options,
                        const std::vector<double>& weights,
                        const RobustFitOptions& options);

// Residuals of a pivot fit for every pose: the lengths |R_i t + p_i - q| - r.
std::vector<double> PivotResiduals(const std::vector<Rigid3d>& T_world_tool,
                                   const Eigen::Vector3d& tip_tool,
                                   const Eigen::Vector3d& pivot_world,
                                   double radius_mm);
}  // namespace retrotrack
