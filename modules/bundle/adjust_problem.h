// The Ceres problem of the network's adjustment (adjust.h) built in one
// place, for the solve and for the covariance of its solution
// (covariance.h): one residual per used observation with the Huber loss,
// parameter blocks per camera (intrinsics in Camera::Params order, the pose
// T_camera_world) and per frame (T_world_object), poses as reprojection.h's
// 6-vectors; with object refinement, per refined target its coordinates
// (with the prior at its nominal place, and the certified distances); the
// world camera's and the fixed cameras' poses and the fixed intrinsics held.
#pragma once

#include <array>
#include <vector>

#include "modules/bundle/adjust.h"

namespace ceres {
class Problem;
}  // namespace ceres

namespace retrotrack {

struct NetworkBlocks {
  explicit NetworkBlocks(const NetworkProblem& problem);

  std::vector<std::array<double, Camera::kNumParams>> intrinsics;
  std::vector<std::array<double, 6>> cameras, frames;
  std::vector<std::array<double, 3>> points;  // refined targets (object frame)
};

// Whether camera c's pose is held (the world camera or a fixed one).
bool IsPoseHeld(const AdjustOptions& options, int c);
// Whether all of camera c's intrinsics are held (fixed_camera_intrinsics).
bool AreIntrinsicsHeld(const AdjustOptions& options, int c);

// Adds to ceres_problem (empty) the residuals of problem's used observations
// over blocks' parameters (which must outlive ceres_problem).
void BuildAdjustProblem(const AdjustOptions& options, const NetworkProblem& problem,
                        NetworkBlocks* blocks, ceres::Problem* ceres_problem);

}  // namespace retrotrack
