#include "modules/tcp/sphere_fit.h"
#include "modules/tcp/pivot_fit.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "modules/core/errors.h"
#include "modules/tcp/robust_stats.h"

namespace retrotrack {
namespace {

constexpr double kExact = 1e-9;

// Points on a sphere within a cap of the given half-angle about `axis`.
std::vector<Eigen::Vector3d> CapPoints(const Eigen::Vector3d& centre, double radius,
                                       const Eigen::Vector3d& axis,
                                       double half_angle_deg, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const Eigen::Vector3d a = axis.normalized();
  const Eigen::Vector3d e1 = a.unitOrthogonal(), e2 = a.cross(e1);
  const double cos_max = std::cos(half_angle_deg * M_PI / 180.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    const double c = 1.0 - (1.0 - cos_max) * uni(rng);
    const double s = std::sqrt(1.0 - c * c);
    const double phi = 2 * M_PI * uni(rng);
    points.push_back(centre +
                     radius * (c * a + s * (std::cos(phi) * e1 + std::sin(phi) * e2)));
  }
  return points;
}

std::vector<Rigid3d> PivotPoses(const Eigen::Vector3d& tip,
                                const Eigen::Vector3d& pivot, double radius, int n,
                                uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(
            Eigen::AngleAxisd(0.6 * uni(rng), Eigen::Vector3d::UnitX())) *
        Eigen::Quaterniond(
            Eigen::AngleAxisd(0.6 * uni(rng), Eigen::Vector3d::UnitY())) *
        Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * uni(rng), Eigen::Vector3d::UnitZ()));
    const Eigen::Vector3d normal =
        Eigen::Vector3d(0.5 * uni(rng), 0.5 * uni(rng), 1.0).normalized();
    // R t + p = pivot + r n.
    const Eigen::Vector3d p = pivot + radius * normal - q * tip;
    poses.emplace_back(q, p);
  }
  return poses;
}

TEST(RobustStats, Quantiles) {
  EXPECT_NEAR(NormalUpperQuantile(0.025), 1.959963985, 1e-8);
  EXPECT_NEAR(ChiSquareUpperQuantile(1, 0.05), 3.841458821, 1e-8);
  EXPECT_NEAR(ChiSquareUpperQuantile(3, 0.05), 7.814727903, 1e-8);
  EXPECT_NEAR(ChiSquareUpperTail(3, 7.814727903), 0.05, 1e-9);
  // Any degrees of freedom (tables of the chi-square law).
  EXPECT_NEAR(ChiSquareUpperQuantile(2, 0.05), 5.991464547, 1e-8);
  EXPECT_NEAR(ChiSquareUpperQuantile(6, 0.01), 16.81189383, 1e-7);
  EXPECT_NEAR(ChiSquareUpperTail(2, 5.991464547), 0.05, 1e-9);
  EXPECT_DOUBLE_EQ(Median({3, 1, 2}), 2.0);
  EXPECT_DOUBLE_EQ(Median({4, 1, 3, 2}), 2.5);
}

TEST(SphereFit, AlgebraicExactFullSphere) {
  const Eigen::Vector3d centre(1, -2, 3);
  const auto points = CapPoints(centre, 5.0, Eigen::Vector3d::UnitZ(), 180.0, 30, 1);
  const SphereFit fit = FitSphereAlgebraic(points);
  EXPECT_LT((fit.centre - centre).norm(), kExact);
  EXPECT_NEAR(fit.radius_mm, 5.0, kExact);
  EXPECT_LT(fit.rms_mm, kExact);
  EXPECT_EQ(fit.num_points, 30);
}

TEST(SphereFit, AlgebraicExactSmallCapFarFromOrigin) {
  // Centring and scaling keep the fit exact for a 3 mm sphere 1.2 m away.
  const Eigen::Vector3d centre(812.1, -40.2, 901.5);
  const auto points = CapPoints(centre, 3.0, Eigen::Vector3d(1, 2, 3), 30.0, 40, 2);
  const SphereFit fit = FitSphereAlgebraic(points);
  EXPECT_LT((fit.centre - centre).norm(), 1e-8);
  EXPECT_NEAR(fit.radius_mm, 3.0, 1e-8);
}

TEST(SphereFit, GeometricExactAndCovariance) {
  const Eigen::Vector3d centre(10, 20, -30);
  const auto exact = CapPoints(centre, 3.0, Eigen::Vector3d::UnitZ(), 50.0, 200, 3);
  const SphereFit fit = FitSphereGeometric(exact);
  EXPECT_LT((fit.centre - centre).norm(), kExact);
  EXPECT_NEAR(fit.radius_mm, 3.0, kExact);

  // With noise, the estimate lies within the stated sigma (repeated trials).
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0.0, 0.01);
  int within = 0;
  const int trials = 40;
  for (int t = 0; t < trials; ++t) {
    auto points = CapPoints(centre, 3.0, Eigen::Vector3d::UnitZ(), 50.0, 200, 10 + t);
    for (auto& p : points) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const SphereFit noisy = FitSphereGeometric(points);
    const double z =
        (noisy.centre.z() - centre.z()) / std::sqrt(noisy.covariance(2, 2));
    within += std::abs(z) < 2.0 ? 1 : 0;
  }
  // About 95% within 2 sigma; 40 trials: at least 32.
  EXPECT_GE(within, 32);
}

TEST(SphereFit, FixedRadiusExactOnSmallCapWithoutStart) {
  const Eigen::Vector3d centre(-41.6, -174.3, -145.9);
  const auto points =
      CapPoints(centre, 3.0, Eigen::Vector3d(0.3, -0.2, 1), 25.0, 60, 5);
  const SphereFit fit = FitSphereFixedRadius(points, 3.0);
  EXPECT_LT((fit.centre - centre).norm(), kExact);
  EXPECT_LT(fit.rms_mm, kExact);
  EXPECT_DOUBLE_EQ(fit.covariance(3, 3), 0.0);
  EXPECT_GT(fit.condition_number, 1.0);
}

TEST(SphereFit, RobustFreeAndFixedRecoverExactSphereAmongOutliers) {
  const Eigen::Vector3d centre(5, 6, 7);
  auto points = CapPoints(centre, 3.0, Eigen::Vector3d::UnitZ(), 60.0, 80, 6);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(-2.0, 2.0);
  for (int i = 0; i < 80; i += 5) {
    points[i] += Eigen::Vector3d(uni(rng), uni(rng), 2.5);  // 16 gross errors
  }
  RobustFitOptions options;
  const SphereFit free_fit = FitSphereRobust(points, {}, options);
  EXPECT_LT((free_fit.centre - centre).norm(), kExact);
  EXPECT_NEAR(free_fit.radius_mm, 3.0, kExact);
  options.radius_mm = 3.0;
  const SphereFit fixed_fit = FitSphereRobust(points, {}, options);
  EXPECT_LT((fixed_fit.centre - centre).norm(), kExact);
  for (int i = 0; i < 80; ++i) {
    EXPECT_EQ(fixed_fit.inlier[i], i % 5 != 0) << "point " << i;
    EXPECT_EQ(free_fit.inlier[i], i % 5 != 0) << "point " << i;
  }
}

TEST(SphereFit, CoplanarTooFewOrNanPointsThrow) {
  std::vector<Eigen::Vector3d> coplanar;
  for (int i = 0; i < 10; ++i) coplanar.emplace_back(std::cos(i), std::sin(i), 0.0);
  EXPECT_THROW(FitSphereAlgebraic(coplanar), InputError);
  EXPECT_THROW(FitSphereAlgebraic({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}), InputError);
  EXPECT_THROW(FitSphereFixedRadius({{0, 0, 0}, {1, 0, 0}}, 3.0), InputError);
  std::vector<Eigen::Vector3d> with_nan = coplanar;
  with_nan[3].x() = std::nan("");
  EXPECT_THROW(FitSphereGeometric(with_nan), InputError);
}

TEST(PivotFit, LinearExact) {
  const Eigen::Vector3d tip(-14.5, 394.6, -7.4), pivot(-804.7, -85.5, -2112.1);
  const auto poses = PivotPoses(tip, pivot, 0.0, 50, 8);
  const PivotFit fit = FitPivot(poses, {});
  EXPECT_LT((fit.tip_tool - tip).norm(), kExact);
  EXPECT_LT((fit.pivot_world - pivot).norm(), kExact);
  EXPECT_LT(fit.rms_mm, kExact);
}

TEST(PivotFit, FixedSphereExact) {
  const Eigen::Vector3d tip(1, 2, 150), pivot(100, 200, 300);
  const auto poses = PivotPoses(tip, pivot, 3.0, 60, 9);
  PivotFitOptions options;
  options.radius_mm = 3.0;
  const PivotFit fit = FitPivot(poses, options);
  EXPECT_LT((fit.tip_tool - tip).norm(), kExact);
  EXPECT_LT((fit.pivot_world - pivot).norm(), kExact);
}

TEST(PivotFit, RobustRejectsGrossErrors) {
  const Eigen::Vector3d tip(-14.5, 394.6, -7.4), pivot(-804.7, -85.5, -2112.1);
  auto poses = PivotPoses(tip, pivot, 0.0, 60, 10);
  for (int i = 0; i < 60; i += 10) poses[i].translation += Eigen::Vector3d(1.5, 0, 0);
  const PivotFit fit = FitPivotRobust(poses, {}, {}, RobustFitOptions());
  EXPECT_LT((fit.tip_tool - tip).norm(), kExact);
  EXPECT_LT((fit.pivot_world - pivot).norm(), kExact);
  for (int i = 0; i < 60; ++i) EXPECT_EQ(fit.inlier[i], i % 10 != 0);
}

TEST(PivotFit, OneRotationThrows) {
  std::vector<Rigid3d> poses(
      10, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3)));
  EXPECT_THROW(FitPivot(poses, {}), InputError);
}

TEST(SphereFit, ZeroRadiusIsTheMeanWithItsStandardError) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 400; ++i) {
    points.push_back(Eigen::Vector3d(1, 2, 3) +
                     Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const SphereFit fit = FitSphereFixedRadius(points, 0.0);
  EXPECT_LT((fit.centre - Eigen::Vector3d(1, 2, 3)).norm(), 0.03);
  // sigma of the mean: 0.1 / sqrt(400) = 0.005.
  EXPECT_NEAR(std::sqrt(fit.covariance(0, 0)), 0.005, 0.0005);
}

TEST(RobustStats, BonferroniTestRejectsOnlyTheGrossError) {
  std::mt19937_64 rng(13);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::vector<double> e;
  for (int i = 0; i < 300; ++i) e.push_back(noise(rng));
  e[17] = 0.2;  // 10 sigma
  const OutlierTestResult test = BonferroniOutlierTest(e, {}, 1, 0.01, 1e-6);
  EXPECT_EQ(test.num_rejected, 1);
  EXPECT_FALSE(test.inlier[17]);
  EXPECT_NEAR(test.scale, 0.02, 0.003);
  // Bound: the (1 - 0.01 / 300 / 2) normal quantile.
  EXPECT_NEAR(test.threshold, NormalUpperQuantile(0.01 / 300 / 2), 1e-9);
}

}  // namespace
}  // namespace retrotrack
