#include "modules/bundle/reprojection.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Geometry>

#include "modules/core/camera.h"
#include "modules/core/errors.h"

namespace retrotrack {

namespace {

// The residual of a point p of the object (in the object's frame).
template <int N, typename T>
bool Residual(const T* intrinsics, const T* T_camera_world, const T* T_world_object,
              const T* p, const Eigen::Vector2d& observed, double inverse_sigma,
              T* residual) {
  T p_world[3];
  ceres::AngleAxisRotatePoint(T_world_object, p, p_world);
  for (int i = 0; i < 3; ++i) p_world[i] += T_world_object[3 + i];
  T p_camera[3];
  ceres::AngleAxisRotatePoint(T_camera_world, p_world, p_camera);
  for (int i = 0; i < 3; ++i) p_camera[i] += T_camera_world[3 + i];
  T uv[2];
  if (!OpenCVProjectN<N>(intrinsics, p_camera, uv)) return false;
  residual[0] = (uv[0] - T(observed.x())) * T(inverse_sigma);
  residual[1] = (uv[1] - T(observed.y())) * T(inverse_sigma);
  return true;
}

template <int N>
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector3d& xyz, const Eigen::Vector2d& uv, double sigma)
      : xyz_(xyz), uv_(uv), inverse_sigma_(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* T_camera_world, const T* T_world_object,
                  T* residual) const {
    const T p[3] = {T(xyz_.x()), T(xyz_.y()), T(xyz_.z())};
    return Residual<N>(intrinsics, T_camera_world, T_world_object, p, uv_,
                       inverse_sigma_, residual);
  }

  const Eigen::Vector3d xyz_;
  const Eigen::Vector2d uv_;
  const double inverse_sigma_;
};

// The same with the target's coordinates a parameter block (object
// refinement).
template <int N>
struct PointReprojectionCost {
  PointReprojectionCost(const Eigen::Vector2d& uv, double sigma)
      : uv_(uv), inverse_sigma_(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* T_camera_world, const T* T_world_object,
                  const T* p, T* residual) const {
    return Residual<N>(intrinsics, T_camera_world, T_world_object, p, uv_,
                       inverse_sigma_, residual);
  }

  const Eigen::Vector2d uv_;
  const double inverse_sigma_;
};

struct DistanceCost {
  DistanceCost(double mm, double sigma_mm) : mm_(mm), inverse_sigma_(1.0 / sigma_mm) {}

  template <typename T>
  bool operator()(const T* a, const T* b, T* residual) const {
    using std::sqrt;
    const T d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    residual[0] =
        (sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - T(mm_)) * T(inverse_sigma_);
    return true;
  }

  const double mm_, inverse_sigma_;
};

template <int N>
ceres::CostFunction* MakeCost(const Eigen::Vector3d* xyz_object,
                              const Eigen::Vector2d& uv_px, double sigma_px) {
  if (xyz_object == nullptr) {
    return new ceres::AutoDiffCostFunction<PointReprojectionCost<N>, 2, 4 + N, 6, 6, 3>(
        new PointReprojectionCost<N>(uv_px, sigma_px));
  }
  return new ceres::AutoDiffCostFunction<ReprojectionCost<N>, 2, 4 + N, 6, 6>(
      new ReprojectionCost<N>(*xyz_object, uv_px, sigma_px));
}

ceres::CostFunction* MakeCostOf(int num_distortion, const Eigen::Vector3d* xyz_object,
                                const Eigen::Vector2d& uv_px, double sigma_px) {
  switch (num_distortion) {
    case 5:
      return MakeCost<5>(xyz_object, uv_px, sigma_px);
    case 8:
      return MakeCost<8>(xyz_object, uv_px, sigma_px);
    case 12:
      return MakeCost<12>(xyz_object, uv_px, sigma_px);
    case 14:
      return MakeCost<14>(xyz_object, uv_px, sigma_px);
    default:
      throw InternalError("MakeReprojectionCost: " + std::to_string(num_distortion) +
                          " distortion coefficients (expected 5, 8, 12 or 14)");
  }
}

}  // namespace

ceres::CostFunction* MakeReprojectionCost(int num_distortion,
                                          const Eigen::Vector3d& xyz_object,
                                          const Eigen::Vector2d& uv_px,
                                          double sigma_px) {
  return MakeCostOf(num_distortion, &xyz_object, uv_px, sigma_px);
}

ceres::CostFunction* MakePointReprojectionCost(int num_distortion,
                                               const Eigen::Vector2d& uv_px,
                                               double sigma_px) {
  return MakeCostOf(num_distortion, nullptr, uv_px, sigma_px);
}

ceres::CostFunction* MakeDistanceCost(double mm, double sigma_mm) {
  return new ceres::AutoDiffCostFunction<DistanceCost, 1, 3, 3>(
      new DistanceCost(mm, sigma_mm));
}

std::array<double, 6> PoseBlock(const Rigid3d& T) {
  const Eigen::AngleAxisd aa(T.rotation.normalized());
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  return {w.x(), w.y(), w.z(), T.translation.x(), T.translation.y(), T.translation.z()};
}

Rigid3d PoseFromBlock(const double* block) {
  const Eigen::Vector3d w(block[0], block[1], block[2]);
  const double angle = w.norm();
  const Eigen::Quaterniond q =
      angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                : Eigen::Quaterniond::Identity();
  return Rigid3d(q, Eigen::Vector3d(block[3], block[4], block[5]));
}

}  // namespace retrotrack
