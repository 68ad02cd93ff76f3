// Rigid transforms named by their frames. `T_a_b` maps coordinates given in
// frame b into frame a: p_a = R_a_b * p_b + t_a_b (spec section 1). Rotations
// are unit Hamilton quaternions, scalar first in files (Eigen's constructor
// order). Euler angles are XYZ fixed angles in degrees,
// R = Rz(rz) * Ry(ry) * Rx(rx) (FANUC W,P,R).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace retrotrack {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& q, const Eigen::Vector3d& t)
      : rotation(q.normalized()), translation(t) {}

  static Rigid3d FromMatrix(const Eigen::Matrix4d& m);
  static Rigid3d FromRotationTranslation(const Eigen::Matrix3d& R,
                                         const Eigen::Vector3d& t);

  Eigen::Matrix4d ToMatrix() const;
  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }

  // T_a_b.Inverse() is T_b_a.
  Rigid3d Inverse() const;

  // p_a = T_a_b * p_b.
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const {
    return rotation * p + translation;
  }
  // T_a_c = T_a_b * T_b_c.
  Rigid3d operator*(const Rigid3d& other) const {
    return Rigid3d(rotation * other.rotation,
                   rotation * other.translation + translation);
  }
};

// R = Rz(rz) * Ry(ry) * Rx(rx), angles in degrees.
Eigen::Matrix3d RotationFromEulerXyzDeg(double rx_deg, double ry_deg, double rz_deg);
// The inverse of RotationFromEulerXyzDeg with ry in [-90, 90]; at gimbal lock
// (|ry| = 90) rx is set to 0 and rz carries the whole rotation about z.
Eigen::Vector3d EulerXyzDegFromRotation(const Eigen::Matrix3d& R);

// Rotation angle between two rotations, in degrees.
double RotationAngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Two unit vectors completing the unit vector n to a right-handed
// orthonormal basis (e1, e2, n).
void OrthonormalBasis(const Eigen::Vector3d& n, Eigen::Vector3d* e1,
                      Eigen::Vector3d* e2);

// A quaternion with non-negative scalar part (q and -q are the same rotation;
// files and logs write this one).
Eigen::Quaterniond CanonicalQuaternion(const Eigen::Quaterniond& q);

}  // namespace retrotrack
