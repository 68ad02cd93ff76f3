#include "modules/core/camera.h"

#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace retrotrack {
namespace {

// The lens of each model: Brown-Conrady (5), then rational (8), thin prism
// (12) and tilted sensor (14) terms of the sizes real metrology lenses need.
Camera TestCamera(int num_distortion = 5) {
  Camera c;
  c.id = "node1";
  c.width = 2448;
  c.height = 2048;
  c.fx = 3478.3;
  c.fy = 3479.1;
  c.cx = 1225.4;
  c.cy = 1019.8;
  c.distortion = {-0.095, 0.13, 2.1e-4, -1.3e-4, -0.031, 0.012, -0.008,
                  0.004,  3e-4, -1e-4,  -2e-4,   5e-5,   2e-3,  -1.5e-3};
  c.num_distortion = num_distortion;
  for (int i = num_distortion; i < Camera::kMaxDistortion; ++i) c.distortion[i] = 0;
  return c;
}

constexpr int kModels[] = {5, 8, 12, 14};

cv::Mat CameraMatrix(const Camera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

cv::Mat DistCoeffs(const Camera& c) {
  cv::Mat d(1, c.num_distortion, CV_64F);
  for (int i = 0; i < c.num_distortion; ++i) d.at<double>(0, i) = c.distortion[i];
  return d;
}

// Points spread over the whole image, corners included, at 1 to 4 m.
std::vector<Eigen::Vector3d> PointsInView(const Camera& c, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, c.width - 0.5),
      v(-0.5, c.height - 0.5), z(1000, 4000);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    // Normalized coordinates from the undistorted grid, slightly beyond the
    // corners.
    const double x = (u(rng) - c.cx) / c.fx * 1.02, y = (v(rng) - c.cy) / c.fy * 1.02;
    const double depth = z(rng);
    points.emplace_back(x * depth, y * depth, depth);
  }
  return points;
}

TEST(Camera, ProjectionAgreesWithOpenCV) {
  for (const int model : kModels) {
    SCOPED_TRACE(model);
    const Camera cam = TestCamera(model);
    const auto points = PointsInView(cam, 2000, 1);
    std::vector<cv::Point3d> cv_points;
    for (const auto& p : points) cv_points.emplace_back(p.x(), p.y(), p.z());
    std::vector<cv::Point2d> cv_uv;
    cv::projectPoints(cv_points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                      CameraMatrix(cam), DistCoeffs(cam), cv_uv);
    double max_err = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(cam.Project(points[i], &uv));
      max_err =
          std::max(max_err, (uv - Eigen::Vector2d(cv_uv[i].x, cv_uv[i].y)).norm());
    }
    EXPECT_LT(max_err, 1e-9);
  }
}

// With the extra coefficients zero a longer model is the 5-coefficient one,
// to the last bit.
TEST(Camera, LongerModelsWithZeroTermsAreBrownConrady) {
  const Camera five = TestCamera(5);
  for (const int model : {8, 12, 14}) {
    Camera longer = five;
    longer.num_distortion = model;
    for (const auto& p : PointsInView(five, 500, 7)) {
      Eigen::Vector2d a, b;
      ASSERT_TRUE(five.Project(p, &a));
      ASSERT_TRUE(longer.Project(p, &b));
      EXPECT_EQ(a, b) << model;
    }
  }
}

TEST(Camera, PointsBehindTheCameraDoNotProject) {
  const Camera cam = TestCamera();
  Eigen::Vector2d uv(7, 7);
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(1, 2, -5), &uv));
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(1, 2, 0), &uv));
  EXPECT_EQ(uv, Eigen::Vector2d(7, 7));
}

TEST(Camera, UndistortionConvergesTo1e10Px) {
  for (const int model : kModels) {
    SCOPED_TRACE(model);
    const Camera cam = TestCamera(model);
    const auto points = PointsInView(cam, 5000, 2);
    double max_err = 0;
    for (const auto& p : points) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(cam.Project(p, &uv));
      const Eigen::Vector2d xy = cam.ImageToNormalized(uv);
      // Round trip in pixels, and against the true normalized point.
      max_err = std::max(max_err, (cam.NormalizedToImage(xy) - uv).norm());
      const Eigen::Vector2d truth(p.x() / p.z(), p.y() / p.z());
      EXPECT_LT((xy - truth).norm() * cam.fx, 1e-9);
    }
    EXPECT_LT(max_err, 1e-10);
  }
}

TEST(Camera, UndistortionAgreesWithOpenCV) {
  for (const int model : kModels) {
    SCOPED_TRACE(model);
    const Camera cam = TestCamera(model);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, cam.width - 1), v(0, cam.height - 1);
    std::vector<cv::Point2d> pixels;
    for (int i = 0; i < 2000; ++i) pixels.emplace_back(u(rng), v(rng));
    std::vector<cv::Point2d> cv_xy;
    // OpenCV iterates a fixed point; give it enough iterations to converge.
    cv::undistortPoints(
        pixels, cv_xy, CameraMatrix(cam), DistCoeffs(cam), cv::noArray(), cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000, 1e-16));
    double max_err_px = 0;
    for (size_t i = 0; i < pixels.size(); ++i) {
      const Eigen::Vector2d xy =
          cam.ImageToNormalized(Eigen::Vector2d(pixels[i].x, pixels[i].y));
      max_err_px = std::max(max_err_px, std::hypot((xy.x() - cv_xy[i].x) * cam.fx,
                                                   (xy.y() - cv_xy[i].y) * cam.fy));
    }
    EXPECT_LT(max_err_px, 1e-9);
  }
}

TEST(Camera, TemplatedProjectionGivesAutodiffJacobians) {
  using Jet = ceres::Jet<double, 3>;
  for (const int model : kModels) {
    SCOPED_TRACE(model);
    const Camera cam = TestCamera(model);
    const auto params = cam.Params();
    std::array<Jet, Camera::kNumParams> jet_params;
    for (int i = 0; i < Camera::kNumParams; ++i) jet_params[i] = Jet(params[i]);
    const Eigen::Vector3d p(310.0, -220.0, 2500.0);
    Jet jp[3] = {Jet(p.x(), 0), Jet(p.y(), 1), Jet(p.z(), 2)};
    Jet uv[2];
    ASSERT_TRUE(OpenCVProject(jet_params.data(), cam.num_distortion, jp, uv));
    const double h = 1e-4;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = h;
      Eigen::Vector2d a, b;
      cam.Project(p + dp, &a);
      cam.Project(p - dp, &b);
      const Eigen::Vector2d numeric = (a - b) / (2 * h);
      EXPECT_NEAR(uv[0].v[k], numeric.x(), 1e-7);
      EXPECT_NEAR(uv[1].v[k], numeric.y(), 1e-7);
    }
  }
}

TEST(Camera, PixelRayPointsAtTheProjectedPoint) {
  const Camera cam = TestCamera();
  const Eigen::Vector3d p(-800, 640, 2300);
  Eigen::Vector2d uv;
  ASSERT_TRUE(cam.Project(p, &uv));
  EXPECT_LT((cam.PixelRay(uv) - p.normalized()).norm(), 1e-12);
}

}  // namespace
}  // namespace retrotrack
