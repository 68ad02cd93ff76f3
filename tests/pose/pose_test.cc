#include <random>

#include <gtest/gtest.h>

#include "modules/core/check.h"
#include "modules/pose/planar.h"
#include "modules/pose/predict.h"
#include "modules/pose/refine.h"

namespace retrotrack {
namespace {

Camera TestCamera(const std::string& id, double k1) {
  Camera c;
  c.id = id;
  c.width = 2448;
  c.height = 2048;
  c.fx = 2400;
  c.fy = 2401;
  c.cx = 1230;
  c.cy = 1020;
  c.distortion = {k1, 0.08, 2e-4, -1e-4, 0.0};
  return c;
}

// A 100 mm cube's corners and face centres, object frame.
std::vector<Eigen::Vector3d> Constellation() {
  std::vector<Eigen::Vector3d> p;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (x != 0 || y != 0 || z != 0) p.emplace_back(50.0 * x, 40.0 * y, 30.0 * z);
  return p;
}

Rigid3d Pose(double rx, double ry, double rz, const Eigen::Vector3d& t) {
  return Rigid3d::FromRotationTranslation(RotationFromEulerXyzDeg(rx, ry, rz), t);
}

// Three cameras around the world origin, 1.5-2 m away.
struct Rig {
  std::vector<Camera> cameras{TestCamera("a", -0.12), TestCamera("b", 0.05),
                              TestCamera("c", -0.02)};
  std::vector<Rigid3d> T_camera_world{Pose(180, 0, 0, {0, 0, 1500}),
                                      Pose(150, 35, 10, {-50, 30, 1800}),
                                      Pose(200, -40, -5, {40, -20, 2000})};
};

std::vector<PoseView> Views(const Rig& rig, const Rigid3d& T_world_object,
                            double noise_px, std::mt19937_64* rng) {
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<PoseView> views(rig.cameras.size());
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    views[c].camera = &rig.cameras[c];
    views[c].T_camera_world = rig.T_camera_world[c];
    for (const Eigen::Vector3d& p : Constellation()) {
      Eigen::Vector2d uv;
      EXPECT_TRUE(
          rig.cameras[c].Project(rig.T_camera_world[c] * (T_world_object * p), &uv));
      if (noise_px > 0) uv += Eigen::Vector2d(noise(*rng), noise(*rng));
      views[c].AddObservation(p, uv, noise_px > 0 ? noise_px : 0.1);
    }
  }
  return views;
}

double PositionErrorMm(const Rigid3d& a, const Rigid3d& b) {
  double worst = 0;
  for (const Eigen::Vector3d& p : Constellation())
    worst = std::max(worst, (a * p - b * p).norm());
  return worst;
}

TEST(RefinePose, ThreeDistortedCamerasRecoverThePoseFromAFarStart) {
  const Rig rig;
  const Rigid3d truth = Pose(10, -20, 30, {15, -10, 40});
  std::mt19937_64 rng(1);
  const std::vector<PoseView> views = Views(rig, truth, 0.0, &rng);
  for (PoseSolver solver : {PoseSolver::kLevenbergMarquardt, PoseSolver::kGaussNewton,
                            PoseSolver::kCeres}) {
    Rigid3d T = Pose(18, -12, 22, {35, 5, 10});  // 10 degrees, 40 mm off
    PoseRefineOptions options;
    options.solver = solver;
    PoseSummary summary;
    ASSERT_TRUE(RefinePose(views, options, &T, &summary));
    EXPECT_TRUE(summary.converged);
    EXPECT_LT(PositionErrorMm(T, truth), 5e-6);  // 5 nm: noise-free images
    EXPECT_LT(summary.rms_px, 1e-7);
    EXPECT_EQ(summary.observations, 3 * 26);
  }
}

TEST(RefinePose, CovarianceMatchesTheScatterOfNoisyFits) {
  const Rig rig;
  const Rigid3d truth = Pose(-5, 12, 80, {0, 20, -30});
  std::mt19937_64 rng(7);
  PoseRefineOptions options;
  options.compute_covariance = true;
  const int trials = 300;
  Eigen::Matrix<double, 6, 6> scatter = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> predicted = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < trials; ++i) {
    const std::vector<PoseView> views = Views(rig, truth, 0.2, &rng);
    Rigid3d T = truth;
    PoseSummary summary;
    ASSERT_TRUE(RefinePose(views, options, &T, &summary));
    // The error as a left update of the truth: T = exp(e) truth.
    const Rigid3d d = T * truth.Inverse();
    const Eigen::AngleAxisd aa(d.rotation);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = aa.angle() * aa.axis();
    e.tail<3>() = d.translation;
    scatter += e * e.transpose() / trials;
    predicted = summary.covariance;
  }
  for (int k = 0; k < 6; ++k) {
    // 300 trials: the variance is known to about 8% (1 sigma); 25% is 3.
    EXPECT_NEAR(scatter(k, k) / predicted(k, k), 1.0, 0.25) << "parameter " << k;
  }
}

// Ceres' fit is the same problem: on noisy images with a Huber loss it ends
// at the same pose and cost as the hand-written solver, and in least squares
// gives the same covariance (with a robust loss Ceres' covariance carries its
// curvature correction of the loss, the hand-written one the IRLS weights).
TEST(RefinePose, CeresGivesTheSamePoseAndCovariance) {
  const Rig rig;
  const Rigid3d truth = Pose(10, -20, 30, {15, -10, 40});
  std::mt19937_64 rng(7);
  const std::vector<PoseView> views = Views(rig, truth, 0.05, &rng);
  PoseRefineOptions options;
  options.loss = PoseLoss::kHuber;
  options.huber_sigmas = 1.0;  // some observations beyond it
  options.compute_covariance = true;
  options.max_iterations = 50;
  Rigid3d ours = Pose(12, -18, 28, {20, -5, 30}), by_ceres = ours;
  PoseSummary a, b;
  ASSERT_TRUE(RefinePose(views, options, &ours, &a));
  options.solver = PoseSolver::kCeres;
  ASSERT_TRUE(RefinePose(views, options, &by_ceres, &b));
  EXPECT_LT(PositionErrorMm(ours, by_ceres), 1e-7);
  EXPECT_LT(RotationAngleDeg(ours.rotation, by_ceres.rotation), 1e-8);
  EXPECT_NEAR(a.final_cost, b.final_cost, 1e-9 * a.final_cost);
  EXPECT_NEAR(a.rms_px, b.rms_px, 1e-9);
  EXPECT_EQ(a.observations, b.observations);
  options.loss = PoseLoss::kLeastSquares;
  options.solver = PoseSolver::kLevenbergMarquardt;
  ASSERT_TRUE(RefinePose(views, options, &ours, &a));
  options.solver = PoseSolver::kCeres;
  ASSERT_TRUE(RefinePose(views, options, &by_ceres, &b));
  EXPECT_LT(PositionErrorMm(ours, by_ceres), 1e-7);
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      EXPECT_NEAR(a.covariance(i, j), b.covariance(i, j),
                  1e-6 * std::sqrt(a.covariance(i, i) * a.covariance(j, j)))
          << i << "," << j;
    }
  }
}

TEST(RefinePose, HuberLossResistsAGrossOutlier) {
  const Rig rig;
  const Rigid3d truth = Pose(30, 10, -40, {-20, 0, 10});
  std::mt19937_64 rng(3);
  std::vector<PoseView> views = Views(rig, truth, 0.05, &rng);
  views[1].uv_px[4] += Eigen::Vector2d(25.0, -18.0);  // a glint taken for a target
  Rigid3d least = truth, huber = truth;
  PoseRefineOptions options;
  ASSERT_TRUE(RefinePose(views, options, &least));
  options.loss = PoseLoss::kHuber;
  ASSERT_TRUE(RefinePose(views, options, &huber));
  EXPECT_GT(PositionErrorMm(least, truth), 0.05);
  EXPECT_LT(PositionErrorMm(huber, truth), 0.3 * PositionErrorMm(least, truth));
}

TEST(RefinePose, TooFewObservationsAreRefusedAndBadOptionsThrow) {
  Camera camera = TestCamera("a", 0.0);
  PoseView view;
  view.camera = &camera;
  view.AddObservation({0, 0, 0}, {1200, 1000});
  view.AddObservation({10, 0, 0}, {1220, 1000});
  view.AddObservation({0, 10, 0}, {1200, 1020});
  Rigid3d T = Pose(0, 0, 0, {0, 0, 1000});
  EXPECT_FALSE(RefinePose(view, PoseRefineOptions(), &T));
  PoseRefineOptions bad;
  bad.max_iterations = 0;
  EXPECT_THROW(bad.Check(), OptionError);
}

// OpenCV's longer models: rational, thin prism and tilted-sensor terms.
Camera LongModelCamera(const std::string& id, double k1, int num_distortion) {
  Camera c = TestCamera(id, k1);
  c.distortion = {k1,    0.08, 2e-4,  -1e-4, 0.0,  0.01, -0.006,
                  0.002, 3e-4, -1e-4, -2e-4, 5e-5, 2e-3, -1.5e-3};
  c.num_distortion = num_distortion;
  for (int i = num_distortion; i < Camera::kMaxDistortion; ++i) c.distortion[i] = 0;
  return c;
}

TEST(RefinePose, LongerDistortionModelsRecoverThePose) {
  for (const int model : {8, 12, 14}) {
    Rig rig;
    rig.cameras = {LongModelCamera("a", -0.12, model),
                   LongModelCamera("b", 0.05, model),
                   LongModelCamera("c", -0.02, model)};
    const Rigid3d truth = Pose(10, -20, 30, {15, -10, 40});
    std::mt19937_64 rng(1);
    const std::vector<PoseView> views = Views(rig, truth, 0.0, &rng);
    for (PoseSolver solver : {PoseSolver::kLevenbergMarquardt, PoseSolver::kCeres}) {
      Rigid3d T = Pose(18, -12, 22, {35, 5, 10});
      PoseRefineOptions options;
      options.solver = solver;
      PoseSummary summary;
      ASSERT_TRUE(RefinePose(views, options, &T, &summary)) << model;
      EXPECT_LT(PositionErrorMm(T, truth), 5e-6) << model;
      EXPECT_LT(summary.rms_px, 1e-7) << model;
    }
  }
}

TEST(DistortionJacobian, MatchesCentralDifferences) {
  for (const Camera& camera :
       {TestCamera("a", -0.12), LongModelCamera("b", -0.12, 8),
        LongModelCamera("c", -0.12, 12), LongModelCamera("d", -0.12, 14)}) {
    SCOPED_TRACE(camera.id);
    for (const Eigen::Vector2d& xy :
         {Eigen::Vector2d(0.3, -0.2), Eigen::Vector2d(-0.45, 0.35)}) {
      const Eigen::Matrix2d J = DistortionJacobian(camera, xy);
      const double h = 1e-6;
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d d = Eigen::Vector2d::Unit(k) * h;
        const Eigen::Vector2d numeric =
            (camera.NormalizedToImage(xy + d) - camera.NormalizedToImage(xy - d)) /
            (2 * h);
        EXPECT_LT((J.col(k) - numeric).norm(), 1e-4) << "column " << k;  // px per unit
      }
    }
  }
}

TEST(PlanarPoses, OneOfThePosesIsTheTruth) {
  const std::array<Eigen::Vector3d, 4> tile = {
      Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(30, 0, 0), Eigen::Vector3d(30, 22, 0),
      Eigen::Vector3d(4, 25, 0)};
  const Rigid3d truth = Pose(160, 25, 15, {20, -30, 900});
  std::array<Eigen::Vector2d, 4> xn;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d X = truth * tile[k];
    xn[k] = X.head<2>() / X.z();
  }
  const std::vector<Rigid3d> poses = PlanarPoses(tile, xn, 2400.0);
  ASSERT_FALSE(poses.empty());
  double best = 1e9;
  for (const Rigid3d& T : poses) {
    for (const Eigen::Vector3d& p : tile)
      best = std::min(best, (T * p - truth * p).norm());
  }
  EXPECT_LT(best, 1e-6);
}

TEST(PredictTargetImages, VisibilityEllipseAndSigma) {
  ObjectModel object;
  Target front, back, oblique;
  front.name = "front";
  front.diameter_mm = 6;
  front.normal = Eigen::Vector3d(0, 0, -1);  // towards the camera below
  back = front;
  back.name = "back";
  back.normal = Eigen::Vector3d(0, 0, 1);
  oblique = front;
  oblique.name = "oblique";
  oblique.xyz = Eigen::Vector3d(40, 0, 0);
  oblique.normal = Eigen::Vector3d(std::sin(1.5), 0, -std::cos(1.5));  // 86 degrees
  object.targets = {front, back, oblique};
  Camera camera = TestCamera("a", 0.0);
  camera.distortion = {0, 0, 0, 0, 0};
  const Rigid3d T(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 1000));
  std::vector<TargetImage> images;
  PredictTargetImages(object, camera, T, PredictOptions(), &images);
  ASSERT_EQ(images.size(), 3u);
  EXPECT_EQ(images[0].state, TargetImage::kSought);
  EXPECT_NEAR(images[0].uv_px.x(), camera.cx, 1e-9);
  EXPECT_NEAR(images[0].size_px.x(), camera.fx * 6 / 1000, 1e-9);
  EXPECT_EQ(images[1].state, TargetImage::kOutOfView);     // faces away
  EXPECT_EQ(images[2].state, TargetImage::kNearlyHidden);  // beyond 85 degrees
  // Sigmas from a fit to the front target and four more points.
  object.targets.resize(1);
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(50, 0, 0), Eigen::Vector3d(0, 50, 0),
        Eigen::Vector3d(-50, 0, 10), Eigen::Vector3d(0, -50, 5)}) {
    Target t = front;
    t.xyz = p;
    object.targets.push_back(t);
  }
  PredictTargetImages(object, camera, T, PredictOptions(), &images);
  PredictImageSigmas(object, camera, T, {0, 1, 2, 3, 4}, 0.1, PosePrior(), &images);
  for (const TargetImage& im : images) {
    EXPECT_GT(im.sigma_px, 0.01);
    EXPECT_LT(im.sigma_px, 0.2);  // a fitted target is predicted to about its noise
  }
}

}  // namespace
}  // namespace retrotrack
