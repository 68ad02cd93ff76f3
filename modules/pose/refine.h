// A constellation's pose from its targets' images in one or many cameras:
// weighted, robust Levenberg-Marquardt on the reprojection error through the
// full camera model (modules/core/camera.h), with the covariance of the pose.
//
// The pose is T_world_object; each view gives its camera's T_camera_world
// (the identity for a single camera, whose frame is then the world). Updates
// are applied on the left, in the world frame: T <- exp([w, dt]) T, so that a
// point X = T p moves by dX = w x X + dt; the covariance is of (w, dt), in
// radians and millimetres, world frame.
//
// Usage:
//   PoseView view;
//   view.camera = &camera;                 // T_camera_world left identity
//   view.AddObservation(target.xyz, uv_px, sigma_px);
//   PoseRefineOptions options;             // least squares, Levenberg-Marquardt
//   PoseSummary summary;
//   if (RefinePose(view, options, &T_camera_object, &summary)) ...
//   summary.covariance, summary.rms_px, summary.max_px
//
// Levenberg-Marquardt's damping starts at options.initial_lambda (times the
// normal matrix's diagonal); with 0, steps are plain Gauss-Newton until one
// would raise the cost; damping then starts at 1e-4, times 10 per refused
// step and divided by 10 per accepted one (down to 1e-12, never 0 again).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "modules/core/camera.h"
#include "modules/core/rigid.h"

namespace retrotrack {

// One camera's observations of the constellation.
struct PoseView {
  const Camera* camera = nullptr;  // not owned; must outlive the refinement
  Rigid3d T_camera_world;
  std::vector<Eigen::Vector3d> xyz_object;  // target positions, object frame, mm
  std::vector<Eigen::Vector2d> uv_px;       // their measured images
  std::vector<double> sigma_px;             // 1-sigma of each image, > 0

  void AddObservation(const Eigen::Vector3d& xyz, const Eigen::Vector2d& uv,
                      double sigma = 1.0) {
    xyz_object.push_back(xyz);
    uv_px.push_back(uv);
    sigma_px.push_back(sigma);
  }
  int size() const { return static_cast<int>(uv_px.size()); }
};

enum class PoseSolver {
  kLevenbergMarquardt,
  // Every step taken, undamped. Naming refines between rounds of gated
  // matching, which take the pose from a rough seed through wrong matches
  // at wide gates; there plain steps name more: refusing those that raise
  // the cost named 0.4% fewer targets (tests/naming, 6000 images).
  kGaussNewton,
  // Ceres' Levenberg-Marquardt with automatic derivatives (ceres_refine.h):
  // the same solution; slower per fit (bench track measures both).
  kCeres,
};

enum class PoseLoss {
  kLeastSquares,
  kHuber,   // quadratic within huber_sigmas normalised residuals, linear beyond
  kCauchy,  // log(1 + s^2 / c^2), c = cauchy_sigmas
};

struct PoseRefineOptions {
  PoseSolver solver = PoseSolver::kLevenbergMarquardt;
  int max_iterations = 20;
  // Stop when the step's norm falls below this times max(1, |t|) (mm).
  double step_tolerance = 1e-10;
  double initial_lambda = 0.0;  // see the file comment
  PoseLoss loss = PoseLoss::kLeastSquares;
  double huber_sigmas = 3.0;
  double cauchy_sigmas = 3.0;
  // Fewer observations than this in all views together: no refinement.
  int min_observations = 4;
  // Compute PoseSummary::covariance at the solution (a 6x6 inversion).
  bool compute_covariance = false;

  void Check() const;  // OptionError naming the field
};

struct PoseSummary {
  bool converged = false;  // the step fell below step_tolerance
  int iterations = 0;
  int observations = 0;
  double initial_cost = 0, final_cost = 0;  // 0.5 sum of (robust) squared sigmas
  double rms_px = 0;  // unweighted image residual of all observations
  double max_px = 0;
  // Of (w, dt) at the solution, from the weighted normal matrix (J^T W J)^-1:
  // the sigmas given are taken as true (multiply by final_cost / dof, the
  // reduced chi-square, to scale by the residuals instead). Zero unless
  // compute_covariance.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int dof() const { return 2 * observations - 6; }
};

// Refines *T_world_object from its starting value; false (and *T unchanged)
// when there are too few observations, a target falls behind a camera, or a
// step is not finite (a singular normal matrix is not reliably detected:
// LDLT solves it in the least-squares sense). Each view's camera must be set.
bool RefinePose(const std::vector<PoseView>& views, const PoseRefineOptions& options,
                Rigid3d* T_world_object, PoseSummary* summary = nullptr);
// The same for one camera.
bool RefinePose(const PoseView& view, const PoseRefineOptions& options,
                Rigid3d* T_world_object, PoseSummary* summary = nullptr);

// The robust scale of 2D residuals given as their lengths in sigmas: their
// median over a 2D Gaussian's (sqrt(2 ln 2)), so 1 when the sigmas are true.
// Reorders *normalised; 0 for none.
double RobustResidualScale(std::vector<double>* normalised);

// d(x/z, y/z) of a point X (camera frame) for the left update of its pose:
// columns w (rotation), then dt.
Eigen::Matrix<double, 2, 6> NormalizedProjectionJacobian(const Eigen::Vector3d& X);

// The camera model's d(u, v) / d(x, y) at normalized coordinates (x, y).
Eigen::Matrix2d DistortionJacobian(const Camera& camera, const Eigen::Vector2d& xy);

}  // namespace retrotrack
