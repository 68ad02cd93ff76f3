// The reprojection cost of network calibration, for Ceres: a target of a
// known object, at its pose in the world, seen by a camera at its pose, through
// the camera's full model (modules/core/camera.h). One translation unit
// (reprojection.cc) instantiates the templates: Ceres' autodiff compiles
// slowly.
//
// Parameter blocks: camera intrinsics [fx, fy, cx, cy, k1, k2, p1, p2, k3,
// ...] (Camera::Params order, 4 + num_distortion of them), the camera's pose
// T_camera_world and the object's pose T_world_object, each as a 6-vector [angle-axis
// (rad), translation (mm)]. Holding T_camera_world constant at the identity makes the
// object's block T_camera_object (one camera's own start, camera_init.h).
//
// Usage:
//   ceres::CostFunction* cost =
//       MakeReprojectionCost(camera.num_distortion, xyz_object, uv_px, sigma_px);
//   problem.AddResidualBlock(cost, loss, intrinsics, T_camera_world, T_world_object);
#pragma once

#include <array>

#include <Eigen/Core>

#include "modules/core/rigid.h"

namespace ceres {
class CostFunction;
}  // namespace ceres

namespace retrotrack {

// Two residuals, (u, v) error over sigma_px; an evaluation with the target
// behind the camera fails (Ceres then rejects the step).
ceres::CostFunction* MakeReprojectionCost(int num_distortion,
                                          const Eigen::Vector3d& xyz_object,
                                          const Eigen::Vector2d& uv_px,
                                          double sigma_px);

// The same with the target's coordinates (object frame, mm) a fourth block
// of 3, for object refinement.
ceres::CostFunction* MakePointReprojectionCost(int num_distortion,
                                               const Eigen::Vector2d& uv_px,
                                               double sigma_px);

// One residual, (|a - b| - mm) / sigma_mm, over two points' blocks of 3: a
// certified distance between two targets.
ceres::CostFunction* MakeDistanceCost(double mm, double sigma_mm);

// A pose as the 6-vector block and back.
std::array<double, 6> PoseBlock(const Rigid3d& T);
Rigid3d PoseFromBlock(const double* block);

}  // namespace retrotrack
