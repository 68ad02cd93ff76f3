// Recalibration from an earlier network (modules/bundle/recalibrate.h) on
// projections through the simulated cell: a node knocked by 1.5 mm and 0.02
// degrees between the two runs is flagged and no other, the new network is
// as accurate as a calibration from scratch and lies in the earlier world; a
// camera the earlier network lacks is started and placed; two nodes of four
// moved cannot be told from two that stayed; no shared camera is an error.
#include "modules/bundle/recalibrate.h"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "modules/bundle/compare.h"
#include "modules/sim/cell.h"
#include "tests/bundle/simulated_views.h"

namespace retrotrack {
namespace {

constexpr double kNoisePx = 0.03;

class RecalibrateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cube_ = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
  }

  // The cell, and the network calibrated from 30 frames of it.
  void MakeEarlier(int cameras) {
    CellOptions cell;
    cell.seed = 8;
    cell.num_cameras = cameras;
    truth_ = MakeCell(cell);
    CalibrationResult result;
    ASSERT_TRUE(CalibrateNetwork(
        ProjectViews(truth_, cube_, RandomVolumePoses(30, 11), kNoisePx, 21),
        CalibrateOptions(), &result))
        << result.error;
    earlier_ = result.network;
  }

  // 30 other frames of the cell as it is now.
  CalibrationInput Later(const Network& now) const {
    return ProjectViews(now, cube_, RandomVolumePoses(30, 12), kNoisePx, 22);
  }

  ObjectModel cube_;
  Network truth_, earlier_;
};

// The points over the volume through the new network against the cell as it
// is now: the figures (0.015 mm RMS after a rigid alignment, 20 ppm).
void ExpectAccurate(const Network& now, const Network& estimate) {
  const NetworkComparison cmp =
      CompareNetworks(now, estimate, Eigen::Vector3d(900, 0, 600),
                      Eigen::Vector3d(500, 500, 300), 300, 1);
  EXPECT_GT(cmp.points, 200);
  EXPECT_LT(cmp.rms_mm, 0.015);
  EXPECT_LT(std::abs(cmp.scale_ppm), 20.0);
}

// Points over the volume in the earlier network's world, projected through
// its cameras `unmoved` and triangulated through the same cameras of
// estimate (linear, from the undistorted rays): RMS distance (mm), no
// alignment.
double EarlierWorldRmsMm(const Network& earlier, const Network& estimate,
                         const std::vector<int>& unmoved) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(-1, 1);
  // The volume's centre in the earlier world: where its first camera looks,
  // at the working distance.
  const Rigid3d T_world_camera = earlier.cameras[unmoved[0]].T_camera_world.Inverse();
  const Eigen::Vector3d centre = T_world_camera * Eigen::Vector3d(0, 0, 2600);
  double sum = 0;
  int points = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d X =
        centre + 300 * Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    bool all = true;
    for (int c : unmoved) {
      const NetworkCamera& r = earlier.cameras[c];
      Eigen::Vector2d uv;
      all =
          all && r.camera.Project(r.T_camera_world * X, &uv) && r.camera.IsInImage(uv);
      if (!all) break;
      const NetworkCamera& e = estimate.cameras[c];
      const Eigen::Vector2d xn = e.camera.ImageToNormalized(uv);
      const Eigen::Matrix<double, 3, 4> P = e.T_camera_world.ToMatrix().topRows<3>();
      const Eigen::RowVector4d r0 = xn.x() * P.row(2) - P.row(0);
      const Eigen::RowVector4d r1 = xn.y() * P.row(2) - P.row(1);
      A += r0.transpose() * r0 + r1.transpose() * r1;
    }
    if (!all) continue;
    const Eigen::Vector4d h =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(A).eigenvectors().col(0);
    sum += (h.hnormalized() - X).squaredNorm();
    ++points;
  }
  EXPECT_GT(points, 100);
  return std::sqrt(sum / std::max(points, 1));
}

TEST_F(RecalibrateTest, AKnockedNodeIsFlaggedAndNoOther) {
  MakeEarlier(4);
  Network now = truth_;
  KnockCamera(&now, 2, 1.5, 0.02, 5);
  CalibrationResult result;
  RecalibrationCheck check;
  ASSERT_TRUE(RecalibrateNetwork(Later(now), earlier_, CalibrateOptions(),
                                 RecalibrateOptions(), &result, &check))
      << result.error;
  EXPECT_EQ(result.network.world, earlier_.world);
  ExpectAccurate(now, result.network);
  for (int c = 0; c < 4; ++c) {
    const CameraMove& m = check.alignment.cameras[c];
    EXPECT_EQ(m.moved, c == 2) << c;
    EXPECT_EQ(m.reference, c);
    // The poses with the lenses held: sigmas of a few hundredths of a mm and
    // a thousandth of a degree (0.03-0.06 mm, 0.0006-0.0009 deg measured).
    EXPECT_GT(m.sigma_dt_mm, 0.01);
    EXPECT_LT(m.sigma_dt_mm, 0.1);
    EXPECT_GT(m.sigma_dr_deg, 0.0002);
    EXPECT_LT(m.sigma_dr_deg, 0.002);
    EXPECT_DOUBLE_EQ(m.limit_dt_mm, std::max(5 * m.sigma_dt_mm, 0.015));
    EXPECT_NEAR(m.lever_mm, 2800, 600);
    EXPECT_LT(result.summary.cameras[c].rms_px, 2 * kNoisePx);
    if (c == 2) {
      // Both networks carry their own errors: sigma 0.06 mm, 0.0009 deg.
      EXPECT_NEAR(m.dt_mm, 1.5, 0.2);
      EXPECT_NEAR(m.dr_deg, 0.02, 0.003);
      EXPECT_GT(check.rms_px_before[c], 20 * kNoisePx);
    } else {
      EXPECT_LT(m.dt_mm, m.limit_dt_mm);
      EXPECT_LT(check.rms_px_before[c], 3 * kNoisePx);
    }
  }
  EXPECT_EQ(check.alignment.unmoved, (std::vector<int>{0, 1, 3}));
  // The new network measures in the earlier world: points projected through
  // the earlier network's unmoved cameras triangulate through the new one
  // where they were.
  // As close as the best rigid alignment of the two brings them.
  Network earlier_unmoved = earlier_;
  earlier_unmoved.cameras.erase(earlier_unmoved.cameras.begin() + 2);
  const Eigen::Vector3d centre =
      earlier_.cameras[0].T_camera_world.Inverse() * Eigen::Vector3d(0, 0, 2600);
  const NetworkComparison best = CompareNetworks(
      earlier_unmoved, result.network, centre, Eigen::Vector3d(300, 300, 300), 200, 3);
  const double world_rms =
      EarlierWorldRmsMm(earlier_, result.network, check.alignment.unmoved);
  // Measured: 0.0068 mm against 0.0064 mm.
  EXPECT_LT(world_rms, 1.25 * best.rms_mm);
  EXPECT_LT(world_rms, 0.015);
  const NetworkCheck file = ToNetworkCheck(earlier_, result, check, "old.json");
  EXPECT_EQ(file.reference, "old.json");
  ASSERT_EQ(file.cameras.size(), 4u);
  EXPECT_TRUE(file.cameras[2].moved);
  EXPECT_DOUBLE_EQ(file.cameras[2].dt_mm, check.alignment.cameras[2].dt_mm);
  EXPECT_EQ(file.extra["aligned_on"].size(), 3u);
  EXPECT_FALSE(file.extra.contains("new_cameras"));
}

// Why the check holds the lenses: freed, a camera's pose trades off against
// its focal length and principal point and is ten times less certain
// (measured: sigma_dt 0.29-0.35 mm against 0.03-0.06 mm), too coarse for a
// 1.5 mm knock at 5 sigma.
TEST_F(RecalibrateTest, TheCheckWithTheLensesFreedIsTenTimesCoarser) {
  MakeEarlier(4);
  Network now = truth_;
  KnockCamera(&now, 2, 1.5, 0.02, 5);
  RecalibrateOptions freed;
  freed.check_with_lenses_held = false;
  CalibrationResult held_result, freed_result;
  RecalibrationCheck held, loose;
  const CalibrationInput later = Later(now);
  ASSERT_TRUE(RecalibrateNetwork(later, earlier_, CalibrateOptions(),
                                 RecalibrateOptions(), &held_result, &held));
  ASSERT_TRUE(RecalibrateNetwork(later, earlier_, CalibrateOptions(), freed,
                                 &freed_result, &loose));
  for (int c = 0; c < 4; ++c) {
    EXPECT_GT(loose.alignment.cameras[c].sigma_dt_mm,
              5 * held.alignment.cameras[c].sigma_dt_mm)
        << c;
    EXPECT_GT(loose.alignment.cameras[c].sigma_dr_deg,
              5 * held.alignment.cameras[c].sigma_dr_deg)
        << c;
  }
  EXPECT_FALSE(loose.alignment.cameras[2].moved);
  EXPECT_TRUE(held.alignment.cameras[2].moved);
}

TEST_F(RecalibrateTest, AStillCellMovesNothing) {
  MakeEarlier(4);
  CalibrationResult result;
  RecalibrationCheck check;
  ASSERT_TRUE(RecalibrateNetwork(Later(truth_), earlier_, CalibrateOptions(),
                                 RecalibrateOptions(), &result, &check))
      << result.error;
  for (const CameraMove& m : check.alignment.cameras) {
    EXPECT_FALSE(m.moved);
    // Noise of two calibrations: hundredths of a millimetre.
    EXPECT_LT(m.dt_mm, 0.03);
  }
  ExpectAccurate(truth_, result.network);
}

TEST_F(RecalibrateTest, TwoKnockedNodesOfFiveAreFlagged) {
  MakeEarlier(5);
  Network now = truth_;
  KnockCamera(&now, 0, 1.5, 0.02, 6);
  KnockCamera(&now, 3, 0.3, 0.05, 7);
  CalibrationResult result;
  RecalibrationCheck check;
  ASSERT_TRUE(RecalibrateNetwork(Later(now), earlier_, CalibrateOptions(),
                                 RecalibrateOptions(), &result, &check))
      << result.error;
  for (int c = 0; c < 5; ++c) {
    EXPECT_EQ(check.alignment.cameras[c].moved, c == 0 || c == 3) << c;
  }
  ExpectAccurate(now, result.network);
}

TEST_F(RecalibrateTest, TwoKnockedNodesOfFourCannotBeTold) {
  MakeEarlier(4);
  Network now = truth_;
  KnockCamera(&now, 0, 1.5, 0.02, 6);
  KnockCamera(&now, 1, 1.0, 0.01, 7);
  CalibrationResult result;
  RecalibrationCheck check;
  EXPECT_FALSE(RecalibrateNetwork(Later(now), earlier_, CalibrateOptions(),
                                  RecalibrateOptions(), &result, &check));
  EXPECT_NE(result.error.find("cannot tell which cameras moved"), std::string::npos)
      << result.error;
}

TEST_F(RecalibrateTest, ACameraTheEarlierNetworkLacksIsStartedAndPlaced) {
  MakeEarlier(5);
  const std::string id = earlier_.cameras[4].camera.id;
  earlier_.cameras.pop_back();
  CalibrationResult result;
  RecalibrationCheck check;
  ASSERT_TRUE(RecalibrateNetwork(Later(truth_), earlier_, CalibrateOptions(),
                                 RecalibrateOptions(), &result, &check))
      << result.error;
  EXPECT_EQ(check.reference[4], -1);
  EXPECT_EQ(check.alignment.unmoved.size(), 4u);
  ExpectAccurate(truth_, result.network);
  const NetworkCheck file = ToNetworkCheck(earlier_, result, check, "old.json");
  EXPECT_EQ(file.cameras.size(), 4u);
  EXPECT_EQ(file.extra["new_cameras"], nlohmann::json::array({id}));
}

TEST_F(RecalibrateTest, AnEarlierNetworkOfOtherCamerasIsAnError) {
  MakeEarlier(4);
  for (NetworkCamera& c : earlier_.cameras) c.camera.id = "other_" + c.camera.id;
  CalibrationResult result;
  RecalibrationCheck check;
  EXPECT_FALSE(RecalibrateNetwork(Later(truth_), earlier_, CalibrateOptions(),
                                  RecalibrateOptions(), &result, &check));
  EXPECT_NE(result.error.find("none of the cameras"), std::string::npos)
      << result.error;
}

}  // namespace
}  // namespace retrotrack
