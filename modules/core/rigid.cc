#include "modules/core/rigid.h"

#include <algorithm>
#include <cmath>

namespace retrotrack {

namespace {
constexpr double kDegPerRad = 180.0 / M_PI;
constexpr double kRadPerDeg = M_PI / 180.0;
}  // namespace

Rigid3d Rigid3d::FromMatrix(const Eigen::Matrix4d& m) {
  return FromRotationTranslation(m.topLeftCorner<3, 3>(), m.topRightCorner<3, 1>());
}

Rigid3d Rigid3d::FromRotationTranslation(const Eigen::Matrix3d& R,
                                         const Eigen::Vector3d& t) {
  // Project onto SO(3) first: recorded matrices are orthonormal only to their
  // printed precision.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d Rn = svd.matrixU() * svd.matrixV().transpose();
  if (Rn.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    Rn = U * svd.matrixV().transpose();
  }
  return Rigid3d(Eigen::Quaterniond(Rn), t);
}

Eigen::Matrix4d Rigid3d::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Rigid3d Rigid3d::Inverse() const {
  const Eigen::Quaterniond q_inv = rotation.conjugate();
  return Rigid3d(q_inv, -(q_inv * translation));
}

Eigen::Matrix3d RotationFromEulerXyzDeg(double rx_deg, double ry_deg, double rz_deg) {
  return (Eigen::AngleAxisd(rz_deg * kRadPerDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(ry_deg * kRadPerDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx_deg * kRadPerDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d EulerXyzDegFromRotation(const Eigen::Matrix3d& R) {
  // R = Rz Ry Rx: R(2,0) = -sin(ry), R(2,1) = cos(ry) sin(rx),
  // R(2,2) = cos(ry) cos(rx), R(1,0) = sin(rz) cos(ry), R(0,0) = cos(rz) cos(ry).
  const double sy = std::clamp(-R(2, 0), -1.0, 1.0);
  const double cy = std::hypot(R(0, 0), R(1, 0));
  double rx, ry, rz;
  ry = std::atan2(sy, cy);
  if (cy > 1e-12) {
    rx = std::atan2(R(2, 1), R(2, 2));
    rz = std::atan2(R(1, 0), R(0, 0));
  } else {
    // Gimbal lock: only rz - rx (ry = +90) or rz + rx (ry = -90) is defined.
    rx = 0.0;
    rz = std::atan2(-R(0, 1), R(1, 1));
  }
  return Eigen::Vector3d(rx, ry, rz) * kDegPerRad;
}

double RotationAngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * kDegPerRad;
}

void OrthonormalBasis(const Eigen::Vector3d& n, Eigen::Vector3d* e1,
                      Eigen::Vector3d* e2) {
  const Eigen::Vector3d helper =
      std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *e1 = helper.cross(n).normalized();
  *e2 = n.cross(*e1);
}

Eigen::Quaterniond CanonicalQuaternion(const Eigen::Quaterniond& q) {
  Eigen::Quaterniond n = q.normalized();
  if (n.w() < 0) n.coeffs() *= -1;
  return n;
}

}  // namespace retrotrack
