#include "modules/core/rigid.h"

#include <random>

#include <gtest/gtest.h>

namespace retrotrack {
namespace {

Rigid3d RandomTransform(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  return Rigid3d(q.normalized(), Eigen::Vector3d(g(rng), g(rng), g(rng)) * 500);
}

TEST(Rigid3d, ComposeAndInvert) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 100; ++i) {
    const Rigid3d T_a_b = RandomTransform(rng), T_b_c = RandomTransform(rng);
    const Eigen::Vector3d p_c(1, -2, 3);
    const Rigid3d T_a_c = T_a_b * T_b_c;
    EXPECT_LT((T_a_c * p_c - T_a_b * (T_b_c * p_c)).norm(), 1e-9);
    EXPECT_LT((T_a_c.Inverse() * (T_a_c * p_c) - p_c).norm(), 1e-9);
    EXPECT_TRUE((T_a_c.ToMatrix() * p_c.homogeneous()).head<3>().isApprox(T_a_c * p_c));
  }
}

TEST(Rigid3d, MatrixRoundTripProjectsOntoRotations) {
  std::mt19937_64 rng(2);
  const Rigid3d T = RandomTransform(rng);
  Eigen::Matrix4d m = T.ToMatrix();
  m.topLeftCorner<3, 3>() *= 1.0 + 1e-7;  // printed to limited precision
  const Rigid3d back = Rigid3d::FromMatrix(m);
  EXPECT_LT(RotationAngleDeg(back.rotation, T.rotation), 1e-6);
  EXPECT_NEAR(back.rotation.norm(), 1.0, 1e-15);
}

TEST(Euler, XyzFixedAnglesMatchTheSpec) {
  // R = Rz(rz) Ry(ry) Rx(rx): rotate about fixed x first.
  const Eigen::Matrix3d R = RotationFromEulerXyzDeg(90, 0, 0);
  EXPECT_LT((R * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  const Eigen::Matrix3d R2 = RotationFromEulerXyzDeg(90, 0, 90);
  // x-rotation maps y to z, then the z-rotation leaves z alone.
  EXPECT_LT((R2 * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  // x axis is untouched by Rx, then Rz(90) maps it to y.
  EXPECT_LT((R2 * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(Euler, RoundTrip) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> a(-179.9, 179.9), b(-89.9, 89.9);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d e(a(rng), b(rng), a(rng));
    const Eigen::Vector3d back =
        EulerXyzDegFromRotation(RotationFromEulerXyzDeg(e.x(), e.y(), e.z()));
    EXPECT_LT((back - e).norm(), 1e-8) << e.transpose();
  }
}

TEST(Euler, GimbalLockStillRepresentsTheRotation) {
  const Eigen::Matrix3d R = RotationFromEulerXyzDeg(30, 90, 10);
  const Eigen::Vector3d e = EulerXyzDegFromRotation(R);
  EXPECT_LT((RotationFromEulerXyzDeg(e.x(), e.y(), e.z()) - R).norm(), 1e-9);
}

TEST(Euler, MatchesThePivotRecording) {
  // First row of testdata/pivot/poses.csv against its matrix in
  // matrices.txt.
  Eigen::Matrix3d R;
  R << 0.2324886024, -0.9449805021, 0.2301324457, -0.9594704509, -0.1840910465,
      0.2133705467, -0.1592656821, -0.2704114914, -0.9494799376;
  const Eigen::Vector3d e = EulerXyzDegFromRotation(
      Rigid3d::FromRotationTranslation(R, Eigen::Vector3d::Zero()).RotationMatrix());
  EXPECT_NEAR(e.x(), -164.1030686325, 1e-6);
  EXPECT_NEAR(e.y(), 9.1642760399, 1e-6);
  EXPECT_NEAR(e.z(), -76.3792263300, 1e-6);
}

TEST(Quaternion, CanonicalHasNonNegativeScalar) {
  const Eigen::Quaterniond q(-0.5, 0.5, -0.5, 0.5);
  const Eigen::Quaterniond c = CanonicalQuaternion(q);
  EXPECT_GE(c.w(), 0);
  EXPECT_LT(RotationAngleDeg(c, q), 1e-9);
}

}  // namespace
}  // namespace retrotrack
