// One camera's intrinsics and object poses from images of the cube alone
// (modules/bundle/camera_init.h): the DLT and its decomposition on exact
// pinhole projections, then the whole initialisation on a distorted camera
// of the simulated cell, from exact and from noisy centres.
#include "modules/bundle/camera_init.h"

#include <random>

#include <gtest/gtest.h>

#include "modules/core/object.h"
#include "modules/pose/predict.h"
#include "modules/sim/cell.h"

namespace retrotrack {
namespace {

struct Scene {
  Network network;
  ObjectModel cube;
  std::vector<Rigid3d> T_world_cube;

  explicit Scene(int frames) {
    CellOptions cell;
    cell.seed = 3;
    network = MakeCell(cell);
    cube = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> uni(-1, 1);
    std::normal_distribution<double> gauss(0, 1);
    const Eigen::Vector3d centre(900, 0, 600), half(550, 550, 350);
    for (int f = 0; f < frames; ++f) {
      const Eigen::Vector3d t =
          centre + half.cwiseProduct(Eigen::Vector3d(uni(rng), uni(rng), uni(rng)));
      const Eigen::Quaterniond q =
          Eigen::Quaterniond(gauss(rng), gauss(rng), gauss(rng), gauss(rng))
              .normalized();
      T_world_cube.emplace_back(q, t);
    }
  }

  // Camera c's images of the cube: every target in view, noise_px on u, v.
  std::vector<ObjectImage> Images(int c, double noise_px, std::mt19937_64* rng) const {
    std::normal_distribution<double> noise(0, noise_px);
    const NetworkCamera& node = network.cameras[c];
    std::vector<ObjectImage> images;
    std::vector<TargetImage> predicted;
    for (size_t f = 0; f < T_world_cube.size(); ++f) {
      const Rigid3d T = node.T_camera_world * T_world_cube[f];
      PredictTargetImages(cube, node.camera, T, PredictOptions(), &predicted);
      ObjectImage image;
      image.frame = static_cast<int>(f);
      for (size_t t = 0; t < cube.targets.size(); ++t) {
        if (predicted[t].state != TargetImage::kSought) continue;
        Eigen::Vector2d uv;
        if (!node.camera.Project(T * cube.targets[t].xyz, &uv)) continue;
        if (noise_px > 0) uv += Eigen::Vector2d(noise(*rng), noise(*rng));
        image.Add(cube.targets[t].xyz, uv, noise_px > 0 ? noise_px : 0.01);
      }
      images.push_back(image);
    }
    return images;
  }
};

TEST(Dlt, ExactPinholeProjectionsGiveTheCameraAndThePose) {
  Camera camera;
  camera.width = 2448;
  camera.height = 2048;
  camera.fx = 3510.5;
  camera.fy = 3498.25;
  camera.cx = 1201.0;
  camera.cy = 1040.5;
  const Rigid3d T(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(30, -20, 1500));
  const ObjectModel cube = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
  std::vector<Eigen::Vector3d> xyz;
  std::vector<Eigen::Vector2d> uv;
  for (const Target& t : cube.targets) {
    Eigen::Vector2d p;
    ASSERT_TRUE(camera.Project(T * t.xyz, &p));
    xyz.push_back(t.xyz);
    uv.push_back(p);
  }
  Eigen::Matrix<double, 3, 4> P;
  ASSERT_TRUE(DltProjection(xyz, uv, &P));
  Eigen::Matrix3d K;
  Rigid3d T_found;
  ASSERT_TRUE(DecomposeProjection(P, &K, &T_found));
  EXPECT_NEAR(K(0, 0), camera.fx, 1e-6);
  EXPECT_NEAR(K(1, 1), camera.fy, 1e-6);
  EXPECT_NEAR(K(0, 2), camera.cx, 1e-6);
  EXPECT_NEAR(K(1, 2), camera.cy, 1e-6);
  EXPECT_NEAR(K(0, 1), 0.0, 1e-6);
  EXPECT_LT((T_found.translation - T.translation).norm(), 1e-6);
  EXPECT_LT(RotationAngleDeg(T_found.rotation, T.rotation), 1e-8);
  // A flat object (one face) is refused.
  std::vector<Eigen::Vector3d> flat(4, Eigen::Vector3d::Zero());
  flat[1] = {10, 0, 0};
  flat[2] = {0, 10, 0};
  flat[3] = {10, 10, 0};
  flat.insert(flat.end(), flat.begin(), flat.end());
  EXPECT_FALSE(DltProjection(flat, std::vector<Eigen::Vector2d>(8), &P));
}

// From exact centres the distorted camera of the cell is recovered to the
// solver's precision, with no start but the images.
TEST(InitializeCamera, ExactCentresRecoverTheDistortedCamera) {
  const Scene scene(40);
  std::mt19937_64 rng(1);
  for (int c : {0, 2}) {
    const Camera& truth = scene.network.cameras[c].camera;
    const std::vector<ObjectImage> images = scene.Images(c, 0.0, &rng);
    CameraInit init;
    ASSERT_TRUE(
        InitializeCamera(images, truth.width, truth.height, CameraInitOptions(), &init))
        << init.error;
    EXPECT_GE(init.dlt_images, 20);
    // The DLT's medians, distortion ignored, are already within 2% ...
    EXPECT_NEAR(init.dlt_median[0], truth.fx, 0.02 * truth.fx);
    // ... and the adjustment takes the rest.
    EXPECT_LT(init.rms_px, 1e-5);
    EXPECT_NEAR(init.camera.fx, truth.fx, 1e-4);
    EXPECT_NEAR(init.camera.fy, truth.fy, 1e-4);
    EXPECT_NEAR(init.camera.cx, truth.cx, 1e-4);
    EXPECT_NEAR(init.camera.cy, truth.cy, 1e-4);
    for (int k = 0; k < 5; ++k) {
      EXPECT_NEAR(init.camera.distortion[k], truth.distortion[k], 1e-6) << "k " << k;
    }
    for (size_t i = 0; i < init.used.size(); ++i) {
      const Rigid3d T_true = scene.network.cameras[c].T_camera_world *
                             scene.T_world_cube[images[init.used[i]].frame];
      EXPECT_LT((init.T_camera_object[i].translation - T_true.translation).norm(),
                1e-5);
    }
  }
}

// With 0.05 px of noise: the residual at the noise, and the model (whose
// principal point trades with the tangential terms, so it is not compared
// alone) predicting the exact, noise-free images to a fraction of the noise.
TEST(InitializeCamera, NoisyCentresGiveTheCameraToTheirPrecision) {
  const Scene scene(60);
  std::mt19937_64 rng(2);
  const int c = 1;
  const Camera& truth = scene.network.cameras[c].camera;
  const std::vector<ObjectImage> images = scene.Images(c, 0.05, &rng);
  const std::vector<ObjectImage> exact = scene.Images(c, 0.0, &rng);
  CameraInit init;
  ASSERT_TRUE(
      InitializeCamera(images, truth.width, truth.height, CameraInitOptions(), &init))
      << init.error;
  // 2 axes of 0.05 px, less the parameters' share of the degrees of freedom.
  EXPECT_NEAR(init.rms_px, 0.05 * std::sqrt(2.0), 0.012);
  EXPECT_NEAR(init.camera.fx, truth.fx, 5.0);
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < init.used.size(); ++i) {
    const ObjectImage& image = exact[init.used[i]];
    for (int k = 0; k < image.size(); ++k) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(
          init.camera.Project(init.T_camera_object[i] * image.xyz_object[k], &uv));
      sum += (uv - image.uv_px[k]).squaredNorm();
      ++n;
    }
  }
  const double model_rms = std::sqrt(sum / n);
  // Least squares leaves the fitted images off the truth by the noise times
  // sqrt(parameters / residuals): each image's pose rests on its own dozen
  // targets. A model biased by wrong intrinsics would be farther off.
  const double parameters = 6.0 * init.used.size() + init.camera.NumParams();
  const double expected = 0.05 * std::sqrt(2.0) * std::sqrt(parameters / (2.0 * n));
  EXPECT_LT(model_rms, 1.25 * expected) << "the model against the noise-free images";
  EXPECT_GT(model_rms, 0.75 * expected);
}

TEST(InitializeCamera, TooFewImagesAreSaid) {
  const Scene scene(2);
  std::mt19937_64 rng(3);
  CameraInit init;
  EXPECT_FALSE(InitializeCamera(scene.Images(0, 0.0, &rng), 2448, 2048,
                                CameraInitOptions(), &init));
  EXPECT_NE(init.error.find("needs 3"), std::string::npos) << init.error;
}

}  // namespace
}  // namespace retrotrack
