// The whole network from images of the cube alone (modules/bundle/calibrate.h)
// on projections through the simulated cell: exact ones give the cell back
// (in the reference camera's world) to the solver's precision, noisy ones to
// the precision the noise allows, with nothing given but the image sizes.
#include "modules/bundle/calibrate.h"

#include "modules/bundle/compare.h"
#include "modules/core/errors.h"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "modules/core/object.h"
#include "modules/pose/predict.h"
#include "modules/sim/cell.h"

namespace retrotrack {
namespace {

struct Scene {
  Network truth;
  std::vector<ObjectModel> objects;

  Scene() {
    CellOptions cell;
    cell.seed = 8;
    truth = MakeCell(cell);
    objects = {ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json"),
               ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/artefact.json")};
  }

  // Frames of the objects at random poses in the working volume; each
  // visible target's image with noise_px.
  CalibrationInput Input(int frames, int n_objects, double noise_px,
                         uint64_t seed) const {
    CalibrationInput input;
    for (const NetworkCamera& c : truth.cameras) {
      input.cameras.push_back({c.camera.id, c.camera.width, c.camera.height});
    }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(-1, 1);
    std::normal_distribution<double> g(0, 1);
    std::vector<TargetImage> predicted;
    for (int f = 0; f < frames; ++f) {
      for (int o = 0; o < n_objects; ++o) {
        const Rigid3d T(Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized(),
                        Eigen::Vector3d(900 + 500 * uni(rng), 500 * uni(rng),
                                        600 + 300 * uni(rng)));
        const ObjectModel& object = objects[o];
        for (size_t c = 0; c < truth.cameras.size(); ++c) {
          const Rigid3d T_camera_object = truth.cameras[c].T_camera_world * T;
          PredictTargetImages(object, truth.cameras[c].camera, T_camera_object,
                              PredictOptions(), &predicted);
          for (size_t t = 0; t < object.targets.size(); ++t) {
            Eigen::Vector2d uv;
            if (predicted[t].state != TargetImage::kSought ||
                !truth.cameras[c].camera.Project(
                    T_camera_object * object.targets[t].xyz, &uv)) {
              continue;
            }
            if (noise_px > 0) uv += noise_px * Eigen::Vector2d(g(rng), g(rng));
            input.Add(static_cast<int>(c), f, o, object.targets[t].xyz, uv,
                      noise_px > 0 ? noise_px : 0.01);
          }
        }
      }
    }
    return input;
  }

  // The truth's camera c in the world of camera `reference`.
  Rigid3d Truth(int c, int reference) const {
    return truth.cameras[c].T_camera_world *
           truth.cameras[reference].T_camera_world.Inverse();
  }
};

TEST(CalibrateNetwork, ExactImagesOfBothObjectsGiveTheCellBack) {
  const Scene scene;
  CalibrationResult result;
  ASSERT_TRUE(CalibrateNetwork(scene.Input(40, 2, 0.0, 1), CalibrateOptions(), &result))
      << result.error;
  EXPECT_LT(result.summary.rms_px, 1e-6);
  EXPECT_EQ(result.summary.rejected, 0);
  for (size_t c = 0; c < scene.truth.cameras.size(); ++c) {
    const Camera& a = result.network.cameras[c].camera;
    const Camera& b = scene.truth.cameras[c].camera;
    EXPECT_EQ(a.id, b.id);
    EXPECT_NEAR(a.fx, b.fx, 1e-5);
    EXPECT_NEAR(a.cy, b.cy, 1e-5);
    EXPECT_NEAR(a.distortion[0], b.distortion[0], 1e-8);
    const Rigid3d truth = scene.Truth(static_cast<int>(c), result.graph.reference);
    EXPECT_LT((result.network.cameras[c].T_camera_world.translation - truth.translation)
                  .norm(),
              1e-6);
  }
}

// 0.05 px of noise (2.5 times the centres' on independent renders), the
// cube alone over 60 frames: points triangulated over the volume through the
// network within 0.02 mm RMS of the truth after a rigid alignment, and its
// scale (held by the cube's coordinates) within 20 ppm (measured: 0.0107 mm,
// -3.1 ppm).
TEST(CalibrateNetwork, NoisyImagesGiveANetworkThatTriangulates) {
  const Scene scene;
  CalibrationResult result;
  ASSERT_TRUE(
      CalibrateNetwork(scene.Input(60, 1, 0.05, 2), CalibrateOptions(), &result))
      << result.error;
  EXPECT_NEAR(result.summary.rms_px, 0.05 * std::sqrt(2.0), 0.01);
  const Eigen::Vector3d centre(900, 0, 600), half(500, 500, 300);
  const NetworkComparison cmp =
      CompareNetworks(scene.truth, result.network, centre, half, 300, 9);
  EXPECT_GT(cmp.points, 200);
  EXPECT_LT(cmp.rms_mm, 0.02);
  EXPECT_LT(std::abs(cmp.scale_ppm), 20.0);
  // The exact network triangulates to nothing.
  EXPECT_LT(CompareNetworks(scene.truth, scene.truth, centre, half, 300, 9).rms_mm,
            1e-6);
}

// --fix: the named parameters of every camera stay at their start (0 for the
// distortion) through the initialisation and the adjustment.
TEST(CalibrateNetwork, FixedParametersStayAtTheirStart) {
  const Scene scene;
  CalibrateOptions options;
  options.init.fixed_intrinsics = FixedIntrinsics({"k3", "p1"});
  options.adjust.fixed_intrinsics = options.init.fixed_intrinsics;
  ASSERT_EQ(options.init.fixed_intrinsics, (std::vector<int>{6, 8}));
  CalibrationResult result;
  ASSERT_TRUE(CalibrateNetwork(scene.Input(30, 1, 0.0, 4), options, &result))
      << result.error;
  for (const NetworkCamera& c : result.network.cameras) {
    EXPECT_EQ(c.camera.distortion[2], 0.0) << c.camera.id;
    EXPECT_EQ(c.camera.distortion[4], 0.0) << c.camera.id;
    EXPECT_NE(c.camera.distortion[3], 0.0) << c.camera.id;
  }
  EXPECT_EQ(FixedIntrinsics({"distortion", "focal"}),
            (std::vector<int>{0, 1, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17}));
  EXPECT_EQ(FixedIntrinsics({"k3", "s1", "tauY"}), (std::vector<int>{8, 12, 17}));
  EXPECT_THROW(FixedIntrinsics({"k7"}), InputError);
  EXPECT_TRUE(IsParameterName("tauX"));
  EXPECT_FALSE(IsParameterName("node1"));
}

// --fix ID: that camera's intrinsics stay at its own start, the others move.
TEST(CalibrateNetwork, ACameraHeldByItsIdKeepsItsStart) {
  const Scene scene;
  CalibrateOptions options;
  const CalibrationInput input = scene.Input(30, 1, 0.0, 4);
  options.fixed_camera_ids = {input.cameras[1].id};
  CalibrationResult result;
  ASSERT_TRUE(CalibrateNetwork(input, options, &result)) << result.error;
  const Camera& held = result.network.cameras[1].camera;
  const Camera& start = result.inits[1].camera;
  EXPECT_EQ(held.Params(), start.Params());
  EXPECT_NE(result.network.cameras[0].camera.Params(), result.inits[0].camera.Params());
}

TEST(CalibrateNetwork, ACameraThatNeverSeesEnoughIsNamed) {
  const Scene scene;
  CalibrationInput input = scene.Input(20, 1, 0.0, 3);
  input.images[2].clear();
  CalibrationResult result;
  EXPECT_FALSE(CalibrateNetwork(input, CalibrateOptions(), &result));
  EXPECT_NE(result.error.find(scene.truth.cameras[2].camera.id), std::string::npos)
      << result.error;
}

}  // namespace
}  // namespace retrotrack
