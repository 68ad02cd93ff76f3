// The whole network from images of the cube alone (modules/bundle/calibrate.h)
// on projections through the simulated cell: exact ones give the cell back
// (in the reference camera's world) to the solver's precision, noisy ones to
// the precision the noise allows, with nothing given but the image sizes.
#include "modules/bundle/calibrate.h"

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

// Points seen by every camera of the true network, triangulated through
// `network` (linear, from the undistorted rays), then aligned rigidly to the
// truth (no scale): the RMS distance, mm. What a network is for.
double TriangulationRms(const Network& truth, const Network& network, int points,
                        uint64_t seed, double* scale_ppm) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1, 1);
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < points; ++i) {
    const Eigen::Vector3d X(900 + 500 * uni(rng), 500 * uni(rng), 600 + 300 * uni(rng));
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    bool all = true;
    for (size_t c = 0; c < truth.cameras.size(); ++c) {
      Eigen::Vector2d uv;
      all = all &&
            truth.cameras[c].camera.Project(truth.cameras[c].T_camera_world * X, &uv);
      const Eigen::Vector2d xn = network.cameras[c].camera.ImageToNormalized(uv);
      const Eigen::Matrix<double, 3, 4> P =
          network.cameras[c].T_camera_world.ToMatrix().topRows<3>();
      const Eigen::RowVector4d r0 = xn.x() * P.row(2) - P.row(0);
      const Eigen::RowVector4d r1 = xn.y() * P.row(2) - P.row(1);
      A += r0.transpose() * r0 + r1.transpose() * r1;
    }
    if (!all) continue;
    const Eigen::Vector4d h =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(A).eigenvectors().col(0);
    a.push_back(h.hnormalized());
    b.push_back(X);
  }
  // Kabsch: b ~ R a + t, then the scale that would fit best.
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= a.size();
  mb /= b.size();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  double na = 0, nab = 0;
  for (size_t i = 0; i < a.size(); ++i) H += (a[i] - ma) * (b[i] - mb).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector3d ra = R * (a[i] - ma);
    sum += (ra - (b[i] - mb)).squaredNorm();
    na += ra.squaredNorm();
    nab += ra.dot(b[i] - mb);
  }
  *scale_ppm = (nab / na - 1.0) * 1e6;
  return std::sqrt(sum / a.size());
}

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
  double scale_ppm = 0;
  const double rms = TriangulationRms(scene.truth, result.network, 300, 9, &scale_ppm);
  EXPECT_LT(rms, 0.02);
  EXPECT_LT(std::abs(scale_ppm), 20.0);
  // The exact network triangulates to nothing.
  double zero_ppm = 0;
  EXPECT_LT(TriangulationRms(scene.truth, scene.truth, 300, 9, &zero_ppm), 1e-6);
  std::printf("noisy calibration: triangulation %.4f mm RMS, scale %+.1f ppm\n", rms,
              scale_ppm);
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
