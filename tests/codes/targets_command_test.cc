// retrotrack targets: sheets of the calib objects, --new designs, exit codes.
#include "apps/targets_command.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "modules/codes/codebook.h"

namespace retrotrack {
namespace {

int RunTargetsWith(std::vector<std::string> args) {
  args.insert(args.begin(), "targets");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return RunTargets(static_cast<int>(argv.size()), argv.data());
}

TEST(TargetsCommand, SheetsAndNewTiles) {
  const std::string dir = std::string(RETROTRACK_BINARY_DIR) + "/codes_targets_test";
  std::filesystem::remove_all(dir);
  const std::string cube = std::string(RETROTRACK_SOURCE_DIR) + "/calib/cube.json";
  const std::string artefact =
      std::string(RETROTRACK_SOURCE_DIR) + "/calib/artefact.json";
  ASSERT_EQ(RunTargetsWith(
                {"--object", cube, "--object", artefact, "--out", dir + "/sheets"}),
            0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/sheets/cube_dot4_0.svg"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/sheets/artefact_dot4_12.svg"));
  ASSERT_EQ(RunTargetsWith({"--new", "3", "--name", "mytool", "--object", cube,
                            "--object", artefact, "--out", dir + "/new"}),
            0);
  const ObjectModel designed = ReadObjectFile(dir + "/new/mytool.json");
  ASSERT_EQ(designed.tiles.size(), 3u);
  EXPECT_EQ(designed.tiles[0].code, "dot4:15");
  // The new codes are free: all three objects validate together.
  EXPECT_NO_THROW(
      BuildCodeBook({ReadObjectFile(cube), ReadObjectFile(artefact), designed}));
  EXPECT_TRUE(std::filesystem::exists(dir + "/new/mytool_dot4_15.svg"));
  EXPECT_EQ(RunTargetsWith({"--new", "12", "--object", cube, "--object", artefact,
                            "--out", dir + "/x"}),
            1);
  EXPECT_EQ(RunTargetsWith({"--out", dir}), 2);
}

}  // namespace
}  // namespace retrotrack
