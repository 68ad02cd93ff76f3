// The adjustment's covariance (modules/bundle/covariance.h) against reality:
// the same cell and object poses calibrated again and again with fresh
// noise, the spread of the results against the sigmas the covariance
// predicts: camera centres, focal lengths and principal points, and the
// moves after aligning onto the truth (modules/bundle/moved_cameras.h).
#include "modules/bundle/covariance.h"

#include <cmath>

#include <gtest/gtest.h>

#include "modules/bundle/moved_cameras.h"
#include "modules/sim/cell.h"
#include "tests/bundle/simulated_views.h"

namespace retrotrack {
namespace {

Eigen::Vector3d Centre(const Rigid3d& T_camera_world) {
  return -(T_camera_world.rotation.inverse() * T_camera_world.translation);
}

// The adjustment of input from the truth (camera 0 holds the world at its
// true pose).
NetworkProblem Adjusted(const Network& truth, const std::vector<Rigid3d>& poses,
                        const CalibrationInput& input, AdjustSummary* summary) {
  NetworkProblem problem;
  for (const NetworkCamera& c : truth.cameras) {
    problem.cameras.push_back({c.camera, c.T_camera_world});
  }
  for (size_t f = 0; f < poses.size(); ++f) {
    problem.frames.push_back({static_cast<int>(f), poses[f]});
  }
  for (size_t c = 0; c < input.images.size(); ++c) {
    for (const auto& [fo, image] : input.images[c]) {
      for (int k = 0; k < image.size(); ++k) {
        problem.observations.push_back({static_cast<int>(c), fo.first,
                                        image.xyz_object[k], image.uv_px[k],
                                        image.sigma_px[k], false});
      }
    }
  }
  AdjustNetwork(AdjustOptions(), &problem, summary);
  return problem;
}

class CovarianceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    CellOptions cell;
    cell.seed = 8;
    truth_ = MakeCell(cell);
    cube_ = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
    poses_ = RandomVolumePoses(12, 3);
  }

  Network truth_;
  ObjectModel cube_;
  std::vector<Rigid3d> poses_;
};

// 40 calibrations of 12 frames with 0.05 px of noise. Pooled over the three
// cameras that do not hold the world, the RMS error of the centres against
// the predicted sigma (root of the covariance's trace) is 1 to within the
// spread 40 repeats allow (about 5%: 10% is four standard errors); the same
// for fx and cx, and for the moves after a rigid alignment on all cameras.
TEST_F(CovarianceTest, PredictsTheSpreadOfRepeatedCalibrations) {
  constexpr int kRepeats = 40;
  const int n = static_cast<int>(truth_.cameras.size());
  double centre2 = 0, centre_predicted2 = 0, fx2 = 0, fx_predicted2 = 0, cx2 = 0,
         cx_predicted2 = 0, dt2 = 0, dt_predicted2 = 0;
  std::vector<double> lever(n, 2800.0);
  for (int r = 0; r < kRepeats; ++r) {
    AdjustSummary summary;
    const NetworkProblem problem = Adjusted(
        truth_, poses_, ProjectViews(truth_, cube_, poses_, 0.05, 100 + r), &summary);
    NetworkCovariance covariance;
    std::string error;
    ASSERT_TRUE(EstimateNetworkCovariance(AdjustOptions(), problem, CovarianceOptions(),
                                          &covariance, &error))
        << error;
    ASSERT_EQ(covariance.cameras.size(), truth_.cameras.size());
    EXPECT_NEAR(covariance.variance_factor, 1.0, 0.1);
    EXPECT_EQ(covariance.cameras[0].pose.norm(), 0.0);  // holds the world
    Network estimate = truth_;
    for (int c = 0; c < n; ++c) {
      const NetworkProblem::CameraState& s = problem.cameras[c];
      estimate.cameras[c].T_camera_world = s.T_camera_world;
      estimate.cameras[c].camera = s.camera;
      const Camera& t = truth_.cameras[c].camera;
      const std::array<double, Camera::kNumParams> sigma =
          covariance.cameras[c].IntrinsicsSigma();
      fx2 += std::pow(s.camera.fx - t.fx, 2);
      fx_predicted2 += sigma[0] * sigma[0];
      cx2 += std::pow(s.camera.cx - t.cx, 2);
      cx_predicted2 += sigma[2] * sigma[2];
      EXPECT_NEAR(covariance.cameras[c].IntrinsicsCorrelation()(0, 0), 1.0, 1e-12);
      if (c == 0) continue;
      centre2 += (Centre(s.T_camera_world) - Centre(truth_.cameras[c].T_camera_world))
                     .squaredNorm();
      centre_predicted2 +=
          CentreCovariance(s.T_camera_world, covariance.cameras[c].pose).trace();
    }
    // The truth has no uncertainty of its own.
    MovedCameraOptions options;
    options.reference_variance_ratio = 0;
    NetworkAlignment alignment;
    ASSERT_TRUE(AlignOnUnmovedCameras(truth_, estimate, covariance.poses, lever,
                                      options, &alignment, &error))
        << error;
    for (const CameraMove& m : alignment.cameras) {
      dt2 += m.dt_mm * m.dt_mm;
      dt_predicted2 += m.sigma_dt_mm * m.sigma_dt_mm;
    }
  }
  const double centre_ratio = std::sqrt(centre2 / centre_predicted2);
  const double fx_ratio = std::sqrt(fx2 / fx_predicted2);
  const double cx_ratio = std::sqrt(cx2 / cx_predicted2);
  const double dt_ratio = std::sqrt(dt2 / dt_predicted2);
  EXPECT_NEAR(centre_ratio, 1.0, 0.1);
  EXPECT_NEAR(fx_ratio, 1.0, 0.1);
  EXPECT_NEAR(cx_ratio, 1.0, 0.1);
  EXPECT_NEAR(dt_ratio, 1.0, 0.1);
  std::printf("spread / predicted sigma: centres %.3f, fx %.3f, cx %.3f, dt %.3f\n",
              centre_ratio, fx_ratio, cx_ratio, dt_ratio);
}

// Sigmas said to be twice the noise: the variance factor (1/4) scales the
// covariance back to what the residuals show.
TEST_F(CovarianceTest, TheVarianceFactorCorrectsWrongSigmas) {
  AdjustSummary summary;
  const NetworkProblem right =
      Adjusted(truth_, poses_, ProjectViews(truth_, cube_, poses_, 0.05, 7), &summary);
  const NetworkProblem wrong = Adjusted(
      truth_, poses_, ProjectViews(truth_, cube_, poses_, 0.05, 7, 0.1), &summary);
  NetworkCovariance a, b, unscaled;
  std::string error;
  ASSERT_TRUE(EstimateNetworkCovariance(AdjustOptions(), right, CovarianceOptions(), &a,
                                        &error));
  ASSERT_TRUE(EstimateNetworkCovariance(AdjustOptions(), wrong, CovarianceOptions(), &b,
                                        &error));
  CovarianceOptions as_given;
  as_given.scale_by_variance_factor = false;
  ASSERT_TRUE(
      EstimateNetworkCovariance(AdjustOptions(), wrong, as_given, &unscaled, &error));
  EXPECT_NEAR(b.variance_factor / a.variance_factor, 0.25, 1e-3);
  EXPECT_GT(a.redundancy, 1000);
  for (size_t c = 1; c < a.cameras.size(); ++c) {
    // The Huber loss weighs the two alike but for the few residuals beyond
    // 3 sigmas: a few percent.
    EXPECT_NEAR(b.cameras[c].pose(3, 3) / a.cameras[c].pose(3, 3), 1.0, 0.05);
    EXPECT_NEAR(unscaled.cameras[c].pose(3, 3) / a.cameras[c].pose(3, 3),
                4.0 / a.variance_factor, 0.2);
  }
}

// Held parameters have no variance, and a held pose none either.
TEST_F(CovarianceTest, HeldParametersHaveNone) {
  AdjustOptions options;
  options.fixed_intrinsics = {4, 8};
  options.fixed_cameras = {2};
  NetworkProblem problem;
  for (const NetworkCamera& c : truth_.cameras) {
    problem.cameras.push_back({c.camera, c.T_camera_world});
  }
  const CalibrationInput input = ProjectViews(truth_, cube_, poses_, 0.05, 9);
  for (size_t f = 0; f < poses_.size(); ++f) problem.frames.push_back({0, poses_[f]});
  for (size_t c = 0; c < input.images.size(); ++c) {
    for (const auto& [fo, image] : input.images[c]) {
      for (int k = 0; k < image.size(); ++k) {
        problem.observations.push_back({static_cast<int>(c), fo.first,
                                        image.xyz_object[k], image.uv_px[k], 0.05,
                                        false});
      }
    }
  }
  AdjustSummary summary;
  AdjustNetwork(options, &problem, &summary);
  NetworkCovariance covariance;
  std::string error;
  ASSERT_TRUE(EstimateNetworkCovariance(options, problem, CovarianceOptions(),
                                        &covariance, &error))
      << error;
  for (const CameraCovariance& c : covariance.cameras) {
    const std::array<double, Camera::kNumParams> sigma = c.IntrinsicsSigma();
    EXPECT_EQ(sigma[4], 0.0);
    EXPECT_EQ(sigma[8], 0.0);
    EXPECT_GT(sigma[5], 0.0);
    EXPECT_EQ(c.IntrinsicsCorrelation()(4, 5), 0.0);
  }
  EXPECT_EQ(covariance.cameras[2].pose.norm(), 0.0);
  EXPECT_EQ((covariance.poses.block<6, 6>(6, 12).norm()), 0.0);
  EXPECT_GT(covariance.cameras[1].pose.norm(), 0.0);
}

}  // namespace
}  // namespace retrotrack
