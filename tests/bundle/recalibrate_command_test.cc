// `retrotrack calibrate --network OLD --check check.json` end to end on the
// simulator's calibration scenario: the cell (OLD: the simulator's own, to
// save a run; tests/bundle/recalibrate_test.cc recalibrates from calibrated
// ones) with node3 knocked by 1.5 mm and 0.02 degrees, a run of the knocked
// cell simulated from its network file and recalibrated from OLD: the check
// flags node3 and no other and the new network triangulates like the
// knocked cell. And the command's failures: an unreadable OLD, an OLD of
// other cameras, --check without --network, --world with --network.
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "apps/commands.h"
#include "modules/bundle/compare.h"
#include "modules/core/network.h"
#include "modules/core/network_check.h"
#include "modules/sim/cell.h"
#include "tests/bundle/run_command.h"
#include "tests/bundle/simulated_views.h"

namespace retrotrack {
namespace {

const std::string kCube = RETROTRACK_SOURCE_DIR "/calib/cube.json";

std::string Dir() {
  return std::string(RETROTRACK_BINARY_DIR) + "/recalibrate_command_test";
}
std::string Later() { return Dir() + "/later"; }   // the knocked cell's run
std::string Old() { return Dir() + "/old.json"; }  // the cell before

class RecalibrateCommand : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::filesystem::remove_all(Dir());
    std::filesystem::create_directories(Dir());
    CellOptions cell;  // as `simulate --seed 4`
    cell.seed = 4;
    const Network old = MakeCell(cell);
    WriteNetworkFile(Old(), old);
    Network knocked = old;
    KnockCamera(&knocked, knocked.FindCamera("node3"), 1.5, 0.02, 3);
    WriteNetworkFile(Dir() + "/knocked.json", knocked);
    ASSERT_EQ(RunArgs(RunSimulate, {"simulate", Later(), "--scenario", "calibration",
                                    "--frames", "24", "--seed", "5", "--network",
                                    Dir() + "/knocked.json", "--quiet"}),
              0);
  }
};

TEST_F(RecalibrateCommand, TheKnockedNodeIsFlaggedAndNoOther) {
  const std::string out = Dir() + "/network.json", check_path = Dir() + "/check.json";
  std::string text;
  ASSERT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--network", Old(),
                     "--out", out, "--check", check_path},
                    &text),
            0)
      << text;
  EXPECT_NE(text.find("moved: node3\n"), std::string::npos) << text;
  const NetworkCheck check = ReadNetworkCheck(check_path);
  EXPECT_EQ(check.reference, Old());
  ASSERT_EQ(check.cameras.size(), 4u);
  for (const NetworkCheckCamera& c : check.cameras) {
    EXPECT_EQ(c.moved, c.id == "node3") << c.id << "\n" << text;
    EXPECT_LT(c.rms_px_after, 0.1) << c.id;
    if (c.id == "node3") {
      // Measured: 1.5027 mm, 0.01978 deg.
      EXPECT_NEAR(c.dt_mm, 1.5, 0.1) << text;
      EXPECT_NEAR(c.dr_deg, 0.02, 0.002) << text;
      EXPECT_GT(c.rms_px_before, 1.0) << text;
    } else {
      EXPECT_LT(c.rms_px_before, 0.1) << c.id;
    }
  }
  const Network network = ReadNetworkFile(out);
  EXPECT_EQ(network.world, ReadNetworkFile(Old()).world);
  const NetworkComparison cmp = CompareNetworks(
      ReadNetworkFile(Dir() + "/knocked.json"), network, Eigen::Vector3d(900, 0, 600),
      Eigen::Vector3d(500, 500, 300), 300, 1);
  EXPECT_GT(cmp.points, 200);
  EXPECT_LT(cmp.rms_mm, 0.015) << text;
  EXPECT_LT(std::abs(cmp.scale_ppm), 20.0) << text;
}

TEST_F(RecalibrateCommand, FailuresAreNamed) {
  std::string err;
  const std::string out = Dir() + "/failed.json";
  // --check without --network: usage.
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--out", out, "--check",
                     Dir() + "/c.json", "--quiet"},
                    nullptr, &err),
            2);
  EXPECT_NE(err.find("--check requires --network"), std::string::npos) << err;
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--out", out, "--network",
                     Old(), "--world", "camera:node1", "--quiet"},
                    nullptr, &err),
            2);
  // The earlier network's lens models and objects: no refinement or model.
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--out", out, "--network",
                     Old(), "--refine-objects", Dir() + "/objects", "--quiet"},
                    nullptr, &err),
            2);
  EXPECT_NE(err.find("--refine-objects"), std::string::npos) << err;
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--out", out, "--network",
                     Old(), "--distortion", "12", "--quiet"},
                    nullptr, &err),
            2);
  // A --fix that is neither a parameter nor a camera.
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--out", out, "--fix",
                     "node9", "--quiet"},
                    nullptr, &err),
            2);
  EXPECT_NE(err.find("--fix node9"), std::string::npos) << err;
  // OLD unreadable.
  const std::string missing = Dir() + "/no_such_network.json";
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--out", out, "--network",
                     missing, "--check", Dir() + "/c.json", "--quiet"},
                    nullptr, &err),
            1);
  EXPECT_NE(err.find(missing), std::string::npos) << err;
  // OLD of other cameras: named before any image is read.
  Network other = ReadNetworkFile(Old());
  for (NetworkCamera& c : other.cameras) c.camera.id = "cell2_" + c.camera.id;
  const std::string other_path = Dir() + "/other.json";
  WriteNetworkFile(other_path, other);
  EXPECT_EQ(RunArgs(RunCalibrate,
                    {"calibrate", Later(), "--object", kCube, "--out", out, "--network",
                     other_path, "--check", Dir() + "/c.json", "--quiet"},
                    nullptr, &err),
            1);
  EXPECT_NE(err.find(other_path + ": holds none of the dataset's cameras"),
            std::string::npos)
      << err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(Dir() + "/c.json"));
}

}  // namespace
}  // namespace retrotrack
