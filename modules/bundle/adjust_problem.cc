#include "modules/bundle/adjust_problem.h"

#include <algorithm>

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>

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
  for (const NetworkProblem::Point& p : problem.points) {
    points.push_back({p.xyz.x(), p.xyz.y(), p.xyz.z()});
  }
}

bool IsPoseHeld(const AdjustOptions& options, int c) {
  return c == options.world_camera ||
         std::find(options.fixed_cameras.begin(), options.fixed_cameras.end(), c) !=
             options.fixed_cameras.end();
}

bool AreIntrinsicsHeld(const AdjustOptions& options, int c) {
  return std::find(options.fixed_camera_intrinsics.begin(),
                   options.fixed_camera_intrinsics.end(),
                   c) != options.fixed_camera_intrinsics.end();
}

void BuildAdjustProblem(const AdjustOptions& options, const NetworkProblem& problem,
                        NetworkBlocks* blocks, ceres::Problem* ceres_problem) {
  for (const NetworkProblem::Observation& o : problem.observations) {
    if (o.rejected) continue;
    const int n = problem.cameras[o.camera].camera.num_distortion;
    if (o.point >= 0) {
      ceres_problem->AddResidualBlock(
          MakePointReprojectionCost(n, o.uv_px, o.sigma_px),
          new ceres::HuberLoss(options.huber_sigmas),
          blocks->intrinsics[o.camera].data(), blocks->cameras[o.camera].data(),
          blocks->frames[o.frame].data(), blocks->points[o.point].data());
      continue;
    }
    ceres_problem->AddResidualBlock(
        MakeReprojectionCost(n, o.xyz_object, o.uv_px, o.sigma_px),
        new ceres::HuberLoss(options.huber_sigmas), blocks->intrinsics[o.camera].data(),
        blocks->cameras[o.camera].data(), blocks->frames[o.frame].data());
  }
  for (size_t p = 0; p < problem.points.size(); ++p) {
    if (!ceres_problem->HasParameterBlock(blocks->points[p].data())) continue;
    const NetworkProblem::Point& point = problem.points[p];
    ceres_problem->AddResidualBlock(
        new ceres::NormalPrior(
            ceres::Matrix(Eigen::Matrix3d::Identity() / point.sigma_mm),
            ceres::Vector(point.nominal)),
        nullptr, blocks->points[p].data());
  }
  for (const NetworkProblem::Distance& d : problem.distances) {
    double* a = blocks->points[d.a].data();
    double* b = blocks->points[d.b].data();
    if (!ceres_problem->HasParameterBlock(a) || !ceres_problem->HasParameterBlock(b)) {
      continue;
    }
    ceres_problem->AddResidualBlock(MakeDistanceCost(d.mm, d.sigma_mm), nullptr, a, b);
  }
  for (size_t c = 0; c < problem.cameras.size(); ++c) {
    double* intrinsics = blocks->intrinsics[c].data();
    double* pose = blocks->cameras[c].data();
    if (!ceres_problem->HasParameterBlock(pose)) continue;
    if (IsPoseHeld(options, static_cast<int>(c))) {
      ceres_problem->SetParameterBlockConstant(pose);
    }
    const bool all_held = AreIntrinsicsHeld(options, static_cast<int>(c));
    const int size = problem.cameras[c].camera.NumParams();
    std::vector<int> fixed;
    for (const int i : options.fixed_intrinsics) {
      if (i < size) fixed.push_back(i);
    }
    if (all_held || static_cast<int>(fixed.size()) >= size) {
      ceres_problem->SetParameterBlockConstant(intrinsics);
    } else if (!fixed.empty()) {
      ceres_problem->SetManifold(intrinsics, new ceres::SubsetManifold(size, fixed));
    }
  }
}

}  // namespace retrotrack
