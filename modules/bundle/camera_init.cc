#include "modules/bundle/camera_init.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <ceres/ceres.h>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "modules/bundle/reprojection.h"
#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/pose/ceres_options.h"
#include "modules/pose/refine.h"

namespace retrotrack {

namespace {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Thinnest over widest spread of the points.
double DepthRatio(const std::vector<Eigen::Vector3d>& xyz) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : xyz) mean += p;
  mean /= static_cast<double>(xyz.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& p : xyz) S += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(S).singularValues();
  return sv[0] > 0 ? std::sqrt(sv[2] / sv[0]) : 0.0;
}

double DltRms(const Matrix34d& P, const std::vector<Eigen::Vector3d>& xyz,
              const std::vector<Eigen::Vector2d>& uv) {
  double sum = 0;
  for (size_t i = 0; i < xyz.size(); ++i) {
    const Eigen::Vector3d x = P * xyz[i].homogeneous();
    sum += (x.hnormalized() - uv[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(xyz.size()));
}

// The per-camera adjustment: intrinsics and every image's pose (the camera
// pose block held at the identity, so the object block is T_camera_object).
double Adjust(const std::vector<ObjectImage>& images, const std::vector<int>& used,
              bool robust, bool fix_k3, const CameraInitOptions& options,
              std::array<double, Camera::kNumParams>* intrinsics,
              std::vector<std::array<double, 6>>* poses) {
  ceres::Problem problem;
  std::array<double, 6> identity = {0, 0, 0, 0, 0, 0};
  for (size_t k = 0; k < used.size(); ++k) {
    const ObjectImage& image = images[used[k]];
    for (int i = 0; i < image.size(); ++i) {
      const double sigma = image.sigma_px.empty() ? 1.0 : image.sigma_px[i];
      ceres::LossFunction* loss =
          robust ? new ceres::HuberLoss(options.huber_sigmas) : nullptr;
      problem.AddResidualBlock(
          MakeReprojectionCost(5, image.xyz_object[i], image.uv_px[i], sigma), loss,
          intrinsics->data(), identity.data(), (*poses)[k].data());
    }
  }
  problem.SetParameterBlockConstant(identity.data());
  std::vector<int> fixed = options.fixed_intrinsics;
  if (fix_k3) fixed.push_back(8);
  std::sort(fixed.begin(), fixed.end());
  fixed.erase(std::unique(fixed.begin(), fixed.end()), fixed.end());
  // The start is the 5-coefficient model: longer lists' indices are ignored.
  constexpr int kSize = 4 + 5;
  fixed.erase(
      std::remove_if(fixed.begin(), fixed.end(), [](int i) { return i >= kSize; }),
      fixed.end());
  if (static_cast<int>(fixed.size()) >= kSize) {
    problem.SetParameterBlockConstant(intrinsics->data());
  } else if (!fixed.empty()) {
    problem.SetManifold(intrinsics->data(), new ceres::SubsetManifold(kSize, fixed));
  }
  ceres::Solver::Options solver =
      PreciseSolverOptions(ceres::DENSE_SCHUR, options.max_iterations, 1e-12, 1);
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (auto& pose : *poses) ordering->AddElementToGroup(pose.data(), 0);
  ordering->AddElementToGroup(intrinsics->data(), 1);
  ordering->AddElementToGroup(identity.data(), 1);
  solver.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  return summary.final_cost;
}

}  // namespace

void CameraInitOptions::Check() const {
  CHECK_OPTION("CameraInitOptions", min_points, min_points >= 6);
  CHECK_OPTION("CameraInitOptions", min_depth_ratio,
               min_depth_ratio >= 0 && min_depth_ratio < 1);
  CHECK_OPTION("CameraInitOptions", max_dlt_rms_px, max_dlt_rms_px > 0);
  CHECK_OPTION("CameraInitOptions", min_images, min_images >= 1);
  CHECK_OPTION("CameraInitOptions", huber_sigmas, huber_sigmas > 0);
  CHECK_OPTION("CameraInitOptions", max_iterations, max_iterations >= 1);
  for (const int index : fixed_intrinsics) {
    if (index < 0 || index >= Camera::kNumParams) {
      throw OptionError("CameraInitOptions.fixed_intrinsics: " + std::to_string(index) +
                        " is not a camera parameter index (0 to 17)");
    }
  }
}

bool DltProjection(const std::vector<Eigen::Vector3d>& xyz,
                   const std::vector<Eigen::Vector2d>& uv, Matrix34d* P) {
  THROW_CHECK_EQ(xyz.size(), uv.size());
  const int n = static_cast<int>(xyz.size());
  if (n < 6 || DepthRatio(xyz) < 1e-3) return false;
  // Normalise: centroids to the origin, mean distances sqrt(3) and sqrt(2).
  Eigen::Vector3d m3 = Eigen::Vector3d::Zero();
  Eigen::Vector2d m2 = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    m3 += xyz[i];
    m2 += uv[i];
  }
  m3 /= n;
  m2 /= n;
  double d3 = 0, d2 = 0;
  for (int i = 0; i < n; ++i) {
    d3 += (xyz[i] - m3).norm();
    d2 += (uv[i] - m2).norm();
  }
  const double s3 = std::sqrt(3.0) * n / d3, s2 = std::sqrt(2.0) * n / d2;
  Eigen::MatrixXd A(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector4d X = (s3 * (xyz[i] - m3)).homogeneous();
    const Eigen::Vector2d x = s2 * (uv[i] - m2);
    A.row(2 * i) << X.transpose(), Eigen::RowVector4d::Zero(), -x.x() * X.transpose();
    A.row(2 * i + 1) << Eigen::RowVector4d::Zero(), X.transpose(),
        -x.y() * X.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd p = svd.matrixV().col(11);
  Matrix34d Pn;
  Pn << p.segment<4>(0).transpose(), p.segment<4>(4).transpose(),
      p.segment<4>(8).transpose();
  Eigen::Matrix3d T2 = Eigen::Matrix3d::Identity();
  T2.topLeftCorner<2, 2>() *= s2;
  T2.topRightCorner<2, 1>() = -s2 * m2;
  Eigen::Matrix4d T3 = Eigen::Matrix4d::Identity();
  T3.topLeftCorner<3, 3>() *= s3;
  T3.topRightCorner<3, 1>() = -s3 * m3;
  *P = T2.inverse() * Pn * T3;
  return P->allFinite();
}

bool DecomposeProjection(const Matrix34d& P_in, Eigen::Matrix3d* K, Rigid3d* T) {
  Matrix34d P = P_in;
  if (P.leftCols<3>().determinant() < 0) P = -P;  // then P = s K [R|t] with s > 0
  const Eigen::Matrix3d M = P.leftCols<3>();
  if (!(std::abs(M.determinant()) > 0) || !M.allFinite()) return false;
  // RQ by QR of the flipped transpose: M = U Q, U upper triangular.
  Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
  J(0, 2) = J(1, 1) = J(2, 0) = 1;
  const Eigen::HouseholderQR<Eigen::Matrix3d> qr((J * M).transpose());
  const Eigen::Matrix3d Q = qr.householderQ();
  const Eigen::Matrix3d R = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d U = J * R.transpose() * J;
  Eigen::Matrix3d rotation = J * Q.transpose();
  // Positive diagonal.
  const Eigen::Vector3d d(U(0, 0) < 0 ? -1 : 1, U(1, 1) < 0 ? -1 : 1,
                          U(2, 2) < 0 ? -1 : 1);
  U = U * d.asDiagonal();
  rotation = d.asDiagonal() * rotation;
  if (rotation.determinant() < 0) return false;
  const Eigen::Vector3d t = U.inverse() * P.col(3);
  *K = U / U(2, 2);
  *T = Rigid3d::FromRotationTranslation(rotation, t);
  return T->translation.allFinite();
}

bool InitializeCamera(const std::vector<ObjectImage>& images, int width, int height,
                      const CameraInitOptions& options, CameraInit* init) {
  options.Check();
  init->camera.width = width;
  init->camera.height = height;
  init->used.clear();
  init->T_camera_object.clear();
  // Every image's DLT.
  std::vector<double> fx, fy, cx, cy;
  std::vector<int> candidates;
  std::vector<Rigid3d> dlt_poses;
  for (size_t i = 0; i < images.size(); ++i) {
    const ObjectImage& image = images[i];
    if (image.size() < options.min_points) continue;
    if (DepthRatio(image.xyz_object) < options.min_depth_ratio) continue;
    Matrix34d P;
    Eigen::Matrix3d K;
    Rigid3d T;
    if (!DltProjection(image.xyz_object, image.uv_px, &P)) continue;
    if (DltRms(P, image.xyz_object, image.uv_px) > options.max_dlt_rms_px) continue;
    if (!DecomposeProjection(P, &K, &T)) continue;
    fx.push_back(K(0, 0));
    fy.push_back(K(1, 1));
    cx.push_back(K(0, 2));
    cy.push_back(K(1, 2));
    candidates.push_back(static_cast<int>(i));
    dlt_poses.push_back(T);
  }
  init->dlt_images = static_cast<int>(candidates.size());
  if (init->dlt_images < options.min_images) {
    init->error = std::to_string(init->dlt_images) + " image(s) with " +
                  std::to_string(options.min_points) +
                  " or more targets spread in depth (needs " +
                  std::to_string(options.min_images) + ")";
    return false;
  }
  init->dlt_median = Eigen::Vector4d(Median(fx), Median(fy), Median(cx), Median(cy));
  Camera& camera = init->camera;
  camera.fx = init->dlt_median[0];
  camera.fy = init->dlt_median[1];
  camera.cx = init->dlt_median[2];
  camera.cy = init->dlt_median[3];
  camera.distortion = {};
  camera.num_distortion = 5;
  // Each image's pose with the common pinhole, from its DLT pose.
  PoseRefineOptions refine;
  refine.loss = PoseLoss::kHuber;
  refine.huber_sigmas = 3.0;
  std::vector<std::array<double, 6>> poses;
  for (size_t k = 0; k < candidates.size(); ++k) {
    const ObjectImage& image = images[candidates[k]];
    PoseView view;
    view.camera = &camera;
    for (int i = 0; i < image.size(); ++i) {
      view.AddObservation(image.xyz_object[i], image.uv_px[i], 1.0);
    }
    Rigid3d T = dlt_poses[k];
    if (!RefinePose(view, refine, &T)) continue;
    init->used.push_back(candidates[k]);
    poses.push_back(PoseBlock(T));
  }
  if (static_cast<int>(init->used.size()) < options.min_images) {
    init->error = "too few images whose pose could be fitted";
    return false;
  }
  std::array<double, Camera::kNumParams> intrinsics = camera.Params();
  Adjust(images, init->used, false, true, options, &intrinsics, &poses);
  Adjust(images, init->used, true, false, options, &intrinsics, &poses);
  camera.SetParams(intrinsics.data());
  // The residuals of every observation of the used images.
  double sum = 0, largest = 0;
  int n = 0;
  for (size_t k = 0; k < init->used.size(); ++k) {
    const Rigid3d T = PoseFromBlock(poses[k].data());
    init->T_camera_object.push_back(T);
    const ObjectImage& image = images[init->used[k]];
    for (int i = 0; i < image.size(); ++i) {
      Eigen::Vector2d uv;
      if (!camera.Project(T * image.xyz_object[i], &uv)) continue;
      const double d2 = (uv - image.uv_px[i]).squaredNorm();
      sum += d2;
      largest = std::max(largest, d2);
      ++n;
    }
  }
  init->observations = n;
  init->rms_px = n > 0 ? std::sqrt(sum / n) : 0.0;
  init->max_px = std::sqrt(largest);
  return true;
}

}  // namespace retrotrack
