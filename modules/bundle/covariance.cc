#include "modules/bundle/covariance.h"

#include <cmath>
#include <utility>

#include <ceres/ceres.h>

#include "modules/bundle/adjust_problem.h"
#include "modules/bundle/reprojection.h"
#include "modules/core/thread_pool.h"

namespace retrotrack {

namespace {

// s0^2 and the redundancy: squared normalised residuals (without the loss)
// over residuals minus free parameters.
void VarianceFactor(ceres::Problem* problem, double* factor, long long* redundancy) {
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.apply_loss_function = false;
  double cost = 0;
  problem->Evaluate(evaluate, &cost, nullptr, nullptr, nullptr);
  std::vector<double*> blocks;
  problem->GetParameterBlocks(&blocks);
  long long free = 0;
  for (double* block : blocks) {
    if (!problem->IsParameterBlockConstant(block)) {
      free += problem->ParameterBlockTangentSize(block);
    }
  }
  *redundancy = problem->NumResiduals() - free;
  *factor = *redundancy > 0 ? 2.0 * cost / static_cast<double>(*redundancy) : 1.0;
}

bool IsFree(ceres::Problem& problem, double* block) {
  return problem.HasParameterBlock(block) && !problem.IsParameterBlockConstant(block);
}

}  // namespace

std::array<double, Camera::kNumParams> CameraCovariance::IntrinsicsSigma() const {
  std::array<double, Camera::kNumParams> sigma;
  for (int i = 0; i < Camera::kNumParams; ++i) {
    sigma[i] = std::sqrt(std::max(0.0, intrinsics(i, i)));
  }
  return sigma;
}

IntrinsicsMatrix CameraCovariance::IntrinsicsCorrelation() const {
  const std::array<double, Camera::kNumParams> sigma = IntrinsicsSigma();
  IntrinsicsMatrix r = IntrinsicsMatrix::Zero();
  for (int i = 0; i < Camera::kNumParams; ++i) {
    for (int j = 0; j < Camera::kNumParams; ++j) {
      if (sigma[i] > 0 && sigma[j] > 0)
        r(i, j) = intrinsics(i, j) / (sigma[i] * sigma[j]);
    }
  }
  return r;
}

bool EstimateNetworkCovariance(const AdjustOptions& adjust,
                               const NetworkProblem& problem,
                               const CovarianceOptions& options,
                               NetworkCovariance* covariance, std::string* error) {
  const int n = static_cast<int>(problem.cameras.size());
  *covariance = NetworkCovariance();
  covariance->cameras.assign(n, CameraCovariance());
  covariance->poses = Eigen::MatrixXd::Zero(6 * n, 6 * n);
  NetworkBlocks blocks(problem);
  ceres::Problem ceres_problem;
  BuildAdjustProblem(adjust, problem, &blocks, &ceres_problem);
  VarianceFactor(&ceres_problem, &covariance->variance_factor, &covariance->redundancy);
  // Every free pose against every other, every free intrinsics block with
  // itself.
  std::vector<std::pair<const double*, const double*>> pairs;
  for (int a = 0; a < n; ++a) {
    if (IsFree(ceres_problem, blocks.intrinsics[a].data())) {
      pairs.emplace_back(blocks.intrinsics[a].data(), blocks.intrinsics[a].data());
    }
    if (!IsFree(ceres_problem, blocks.cameras[a].data())) continue;
    for (int b = a; b < n; ++b) {
      if (IsFree(ceres_problem, blocks.cameras[b].data())) {
        pairs.emplace_back(blocks.cameras[a].data(), blocks.cameras[b].data());
      }
    }
  }
  if (pairs.empty()) return true;
  ceres::Covariance::Options covariance_options;
  covariance_options.num_threads = GlobalThreadPool().num_threads();
  ceres::Covariance ceres_covariance(covariance_options);
  if (!ceres_covariance.Compute(pairs, &ceres_problem)) {
    *error =
        "the adjustment's covariance cannot be computed (a parameter the images do "
        "not determine: rank-deficient Jacobian)";
    return false;
  }
  const double scale =
      options.scale_by_variance_factor ? covariance->variance_factor : 1.0;
  for (const auto& [first, second] : pairs) {
    for (int a = 0; a < n; ++a) {
      if (first == blocks.intrinsics[a].data()) {
        // The block is the camera's model's size (4 + its distortion count);
        // the rest of the 18 x 18 matrix stays 0.
        const int size = problem.cameras[a].camera.NumParams();
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(size,
                                                                                 size);
        ceres_covariance.GetCovarianceBlock(first, second, c.data());
        covariance->cameras[a].intrinsics.setZero();
        covariance->cameras[a].intrinsics.topLeftCorner(size, size) = scale * c;
      }
      if (first != blocks.cameras[a].data()) continue;
      for (int b = a; b < n; ++b) {
        if (second != blocks.cameras[b].data()) continue;
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
        ceres_covariance.GetCovarianceBlock(first, second, c.data());
        covariance->poses.block<6, 6>(6 * a, 6 * b) = scale * c;
        covariance->poses.block<6, 6>(6 * b, 6 * a) = scale * c.transpose();
      }
    }
  }
  for (int a = 0; a < n; ++a) {
    covariance->cameras[a].pose = covariance->poses.block<6, 6>(6 * a, 6 * a);
  }
  return true;
}

Eigen::Matrix3d CentreCovariance(const Rigid3d& T_camera_world,
                                 const Matrix6d& pose_covariance) {
  const std::array<double, 6> block = PoseBlock(T_camera_world);
  const auto centre = [](std::array<double, 6> b) {
    const Rigid3d T = PoseFromBlock(b.data());
    return Eigen::Vector3d(-(T.rotation.inverse() * T.translation));
  };
  Eigen::Matrix<double, 3, 6> J;
  for (int i = 0; i < 6; ++i) {
    const double h = i < 3 ? 1e-6 : 1e-3;
    std::array<double, 6> plus = block, minus = block;
    plus[i] += h;
    minus[i] -= h;
    J.col(i) = (centre(plus) - centre(minus)) / (2 * h);
  }
  return J * pose_covariance * J.transpose();
}

}  // namespace retrotrack
