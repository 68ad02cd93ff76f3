#include "modules/bundle/adjust_problem.h"

#include <algorithm>

#include <ceres/ceres.h>

#include "modules/bundle/reprojection.h"

namespace retrotrack {

NetworkBlocks::NetworkBlocks(const NetworkProblem& problem) {
  for (const NetworkProblem::CameraState& c : problem.cameras) {
    intrinsics.push_back(c.camera.Params());
    cameras.push_back(PoseBlock(c.T_camera_world));
  }
  for (const NetworkProblem::Frame& f : problem.frames) {
    frames.push_back(PoseBlock(f.T_world_object));
  }
}

bool IsPoseHeld(const AdjustOptions& options, int c) {
  return c == options.world_camera ||
         std::find(options.fixed_cameras.begin(), options.fixed_cameras.end(), c) !=
             options.fixed_cameras.end();
}

void BuildAdjustProblem(const AdjustOptions& options, const NetworkProblem& problem,
                        NetworkBlocks* blocks, ceres::Problem* ceres_problem) {
  for (const NetworkProblem::Observation& o : problem.observations) {
    if (o.rejected) continue;
    ceres_problem->AddResidualBlock(
        MakeReprojectionCost(o.xyz_object, o.uv_px, o.sigma_px),
        new ceres::HuberLoss(options.huber_sigmas), blocks->intrinsics[o.camera].data(),
        blocks->cameras[o.camera].data(), blocks->frames[o.frame].data());
  }
  for (size_t c = 0; c < problem.cameras.size(); ++c) {
    double* intrinsics = blocks->intrinsics[c].data();
    double* pose = blocks->cameras[c].data();
    if (!ceres_problem->HasParameterBlock(pose)) continue;
    if (IsPoseHeld(options, static_cast<int>(c))) {
      ceres_problem->SetParameterBlockConstant(pose);
    }
    const bool all_held =
        std::find(options.fixed_camera_intrinsics.begin(),
                  options.fixed_camera_intrinsics.end(),
                  static_cast<int>(c)) != options.fixed_camera_intrinsics.end();
    if (all_held || options.fixed_intrinsics.size() >= Camera::kNumParams) {
      ceres_problem->SetParameterBlockConstant(intrinsics);
    } else if (!options.fixed_intrinsics.empty()) {
      ceres_problem->SetManifold(
          intrinsics,
          new ceres::SubsetManifold(Camera::kNumParams, options.fixed_intrinsics));
    }
  }
}

}  // namespace retrotrack
