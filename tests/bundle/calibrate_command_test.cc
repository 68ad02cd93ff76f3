// `retrotrack calibrate` end to end on the simulator's calibration scenario
// (40 frames of the cube moved through the volume, 4 cameras), from the
// images alone: the network triangulates over the volume like the true one,
// --world moves the world, the exports read back (OpenCV, COLMAP), and a
// camera without images is named.
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "apps/commands.h"
#include "modules/bundle/compare.h"
#include "modules/core/dataset.h"
#include "modules/core/network.h"
#include "tests/bundle/colmap_model.h"
#include "tests/bundle/run_command.h"

namespace retrotrack {
namespace {

const std::string kCube = RETROTRACK_SOURCE_DIR "/calib/cube.json";

std::string Dir() {
  return std::string(RETROTRACK_BINARY_DIR) + "/calibrate_command_test";
}
std::string Sim() { return Dir() + "/sim"; }

// The simulated dataset and one calibration of it, with its exports.
class CalibrateCommand : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::filesystem::remove_all(Dir());
    std::filesystem::create_directories(Dir());
    ASSERT_EQ(RunArgs(RunSimulate, {"simulate", Sim(), "--scenario", "calibration",
                                    "--frames", "40", "--seed", "4", "--quiet"}),
              0);
    calibrate_exit_ = RunArgs(RunCalibrate,
                              {"calibrate", Sim(), "--object", kCube, "--out", Out(),
                               "--opencv", Yaml(), "--colmap", Colmap()},
                              &calibrate_stdout_);
  }
  static std::string Out() { return Dir() + "/network.json"; }
  static std::string Yaml() { return Dir() + "/network.yaml"; }
  static std::string Colmap() { return Dir() + "/colmap"; }

  static int calibrate_exit_;
  static std::string calibrate_stdout_;
};

int CalibrateCommand::calibrate_exit_ = -1;
std::string CalibrateCommand::calibrate_stdout_;

TEST_F(CalibrateCommand, TheNetworkFromImagesAloneTriangulatesLikeTheTrueOne) {
  const std::string out = Out(), yaml = Yaml();
  const std::string& text = calibrate_stdout_;
  ASSERT_EQ(calibrate_exit_, 0) << text;
  const Network network = ReadNetworkFile(out);
  const Network truth = ReadNetworkFile(Sim() + "/network_truth.json");
  ASSERT_EQ(network.cameras.size(), truth.cameras.size());
  EXPECT_NE(network.world.find("frame of camera"), std::string::npos);
  const NetworkComparison cmp =
      CompareNetworks(truth, network, Eigen::Vector3d(900, 0, 600),
                      Eigen::Vector3d(500, 500, 300), 300, 1);
  EXPECT_GT(cmp.points, 200);
  // The issue's figures: 0.015 mm after a rigid alignment, 20 ppm.
  EXPECT_LT(cmp.rms_mm, 0.015) << text;
  EXPECT_LT(std::abs(cmp.scale_ppm), 20.0) << text;
  for (const NetworkCamera& c : network.cameras) {
    ASSERT_TRUE(c.extra.contains("rms_px"));
    EXPECT_LT(c.extra["rms_px"].get<double>(), 0.1) << c.camera.id;
    // The simulator's lenses are Brown-Conrady: no camera needs more.
    EXPECT_EQ(c.camera.num_distortion, 5) << c.camera.id;
    ASSERT_TRUE(c.extra.contains("quality")) << c.camera.id;
    EXPECT_GT(c.extra["quality"]["coverage"].get<double>(), 0.3) << c.camera.id;
    // The parameters' sigmas from the covariance, and the truth within them
    // (the world's camera aside, intrinsics do not depend on the world).
    ASSERT_TRUE(c.extra.contains("sigma")) << c.camera.id;
    const Camera& t = truth.cameras[truth.FindCamera(c.camera.id)].camera;
    const double sigma_fx = c.extra["sigma"]["fx"].get<double>();
    const double sigma_cx = c.extra["sigma"]["cx"].get<double>();
    EXPECT_GT(sigma_fx, 0.01) << c.camera.id;
    EXPECT_LT(sigma_fx, 2.0) << c.camera.id;
    EXPECT_LT(std::abs(c.camera.fx - t.fx), 6 * sigma_fx) << c.camera.id;
    EXPECT_LT(std::abs(c.camera.cx - t.cx), 6 * sigma_cx) << c.camera.id;
  }
  ASSERT_TRUE(network.extra.contains("objects"));
  EXPECT_LT(network.extra["objects"][0]["residual_rms_mm"].get<double>(), 0.05);
  EXPECT_TRUE(network.extra["warnings"].empty()) << network.extra["warnings"].dump();
  // The OpenCV export, read back by OpenCV: the same cameras.
  cv::FileStorage fs(yaml, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  const cv::FileNode cameras = fs["cameras"];
  ASSERT_EQ(cameras.size(), network.cameras.size());
  for (size_t c = 0; c < network.cameras.size(); ++c) {
    const cv::FileNode node = cameras[static_cast<int>(c)];
    const NetworkCamera& nc = network.cameras[c];
    EXPECT_EQ(static_cast<std::string>(node["id"]), nc.camera.id);
    EXPECT_EQ(static_cast<int>(node["image_width"]), nc.camera.width);
    cv::Mat K, d, R, T;
    node["camera_matrix"] >> K;
    node["distortion_coefficients"] >> d;
    node["R"] >> R;
    node["T"] >> T;
    EXPECT_NEAR(K.at<double>(0, 0), nc.camera.fx, 1e-9);
    EXPECT_NEAR(K.at<double>(1, 2), nc.camera.cy, 1e-9);
    EXPECT_NEAR(d.at<double>(0, 4), nc.camera.distortion[4], 1e-12);
    // x_camera = R x_world + T for a world point.
    const Eigen::Vector3d X(900, 10, 600);
    const Eigen::Vector3d expected = nc.T_camera_world * X;
    cv::Mat x = R * (cv::Mat_<double>(3, 1) << X.x(), X.y(), X.z()) + T;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(x.at<double>(i), expected[i], 1e-9);
  }
  // The world at camera node3: that camera at the identity.
  const std::string moved = Dir() + "/network_node3.json";
  ASSERT_EQ(RunArgs(RunCalibrate, {"calibrate", Sim(), "--object", kCube, "--out",
                                   moved, "--world", "camera:node3", "--quiet"}),
            0);
  const Network at3 = ReadNetworkFile(moved);
  const Rigid3d& T3 = at3.cameras[at3.FindCamera("node3")].T_camera_world;
  EXPECT_LT(T3.translation.norm(), 1e-9);
  EXPECT_NE(at3.world.find("node3"), std::string::npos);
  // The same network in another world: the same triangulation.
  EXPECT_NEAR(CompareNetworks(truth, at3, Eigen::Vector3d(900, 0, 600),
                              Eigen::Vector3d(500, 500, 300), 300, 1)
                  .rms_mm,
              cmp.rms_mm, 1e-6);
}

// --colmap: the network's cameras in cameras.txt to 1e-9, every observation
// the adjustment kept a keypoint, and COLMAP reads the model with every
// camera and the keypoints of its points.
TEST_F(CalibrateCommand, TheColmapModelHoldsTheNetworkAndColmapReadsIt) {
  ASSERT_EQ(calibrate_exit_, 0) << calibrate_stdout_;
  const Network network = ReadNetworkFile(Out());
  const auto cameras = testing_colmap::ReadColmapCameras(Colmap() + "/cameras.txt");
  ASSERT_EQ(cameras.size(), network.cameras.size());
  int kept = 0;
  for (size_t c = 0; c < network.cameras.size(); ++c) {
    const Camera& cam = network.cameras[c].camera;
    const std::vector<double>& p = cameras.at(c + 1).params;
    ASSERT_EQ(p.size(), 12u);
    EXPECT_NEAR(p[0], cam.fx, 1e-9);
    EXPECT_NEAR(p[1], cam.fy, 1e-9);
    EXPECT_NEAR(p[2] - 0.5, cam.cx, 1e-9);
    EXPECT_NEAR(p[3] - 0.5, cam.cy, 1e-9);
    for (int i = 0; i < 8; ++i) {
      EXPECT_NEAR(p[4 + i], i < cam.num_distortion ? cam.distortion[i] : 0.0, 1e-9)
          << cam.id << " term " << i;
    }
    kept += network.cameras[c].extra["observations"].get<int>();
  }
  // Every kept observation a keypoint; those of points the observations.
  int keypoints = 0, linked = 0;
  for (const auto& [id, image] :
       testing_colmap::ReadColmapImages(Colmap() + "/images.txt")) {
    keypoints += static_cast<int>(image.point3d.size());
    for (long p : image.point3d) linked += p != -1;
  }
  EXPECT_EQ(keypoints, kept);
  EXPECT_GT(linked, kept * 3 / 4);
  EXPECT_NE(calibrate_stdout_.find(std::to_string(kept) + " keypoints"),
            std::string::npos)
      << calibrate_stdout_;
  if (!testing_colmap::ColmapInstalled()) {
    GTEST_SKIP() << "colmap is not installed (Debian package colmap; "
                    "scripts/install-deps installs it): the model was not read by "
                    "COLMAP";
  }
  const testing_colmap::ColmapAnalysis a = testing_colmap::AnalyzeColmapModel(Colmap());
  ASSERT_EQ(a.exit_code, 0) << a.output;
  EXPECT_EQ(a.cameras, static_cast<long>(network.cameras.size())) << a.output;
  EXPECT_EQ(a.registered, static_cast<long>(network.cameras.size())) << a.output;
  EXPECT_EQ(a.observations, linked) << a.output;
  // Each point seen by two cameras or more: at most half as many points as
  // observations.
  EXPECT_GT(a.points, 0) << a.output;
  EXPECT_LE(a.points, linked / 2) << a.output;
  EXPECT_LT(a.mean_error_px, 0.1) << a.output;
  // COLMAP's reprojection error of the model is ours.
  std::string output;
  const double ours = testing_colmap::OurInitialCostPx(Colmap(), network);
  EXPECT_GT(ours, 0.005);
  EXPECT_NEAR(testing_colmap::ColmapInitialCostPx(Colmap(), Dir() + "/colmap_adjusted",
                                                  &output),
              ours, 1e-5)
      << output;
}

TEST_F(CalibrateCommand, ACameraWithoutImagesIsNamedAndABadWorldIsAUsageOfNothing) {
  const std::string partial = Dir() + "/partial";
  std::filesystem::remove_all(partial);
  std::filesystem::copy(Sim(), partial, std::filesystem::copy_options::recursive);
  std::filesystem::remove_all(partial + "/node2");
  std::string err;
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", partial, "--object", kCube, "--out",
                     Dir() + "/x.json", "--quiet"},
                    nullptr, &err),
            1);
  EXPECT_NE(err.find("node2"), std::string::npos) << err;
  EXPECT_NE(err.find("--allow-missing"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(Dir() + "/x.json"));
  // --allow-missing: the others calibrated, node2 left out with a warning.
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", partial, "--object", kCube, "--out",
                     Dir() + "/x.json", "--allow-missing", "--quiet"},
                    nullptr, &err),
            0)
      << err;
  EXPECT_NE(err.find("warning"), std::string::npos) << err;
  EXPECT_NE(err.find("node2"), std::string::npos) << err;
  const Network three = ReadNetworkFile(Dir() + "/x.json");
  EXPECT_EQ(three.cameras.size(), 3u);
  EXPECT_EQ(three.FindCamera("node2"), -1);
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Sim(), "--object", kCube, "--out", Dir() + "/y.json",
                     "--world", "camera:node9", "--quiet"},
                    nullptr, &err),
            1);
  EXPECT_NE(err.find("node9"), std::string::npos) << err;
}

}  // namespace
}  // namespace retrotrack
