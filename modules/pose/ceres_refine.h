// RefinePose by Ceres (PoseSolver::kCeres): the weighted, robust
// reprojection fit of refine.h with Ceres' Levenberg-Marquardt and automatic
// derivatives through the full camera model, with the covariance from
// ceres::Covariance at the solution. Same inputs, outputs and conventions as
// RefinePose, which calls it for kCeres; the hand-written solver is the
// default (tracking measures both: bench track).
#pragma once

#include <vector>

#include "modules/pose/refine.h"

namespace retrotrack {

bool RefinePoseCeres(const std::vector<PoseView>& views,
                     const PoseRefineOptions& options, Rigid3d* T_world_object,
                     PoseSummary* summary = nullptr);

}  // namespace retrotrack
