// retrotrack detect on a small dataset made here: good, missing, corrupt and
// wrongly sized images.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "apps/commands.h"
#include "modules/core/dataset.h"
#include "modules/core/detections.h"
#include "modules/image/image.h"
#include "modules/sim/render.h"
#include "modules/sim/target_field.h"

namespace retrotrack {
namespace {

int RunDetectArgs(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return RunDetect(static_cast<int>(argv.size()), argv.data());
}

class DetectCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/detect_command";
    std::filesystem::remove_all(dir_);
    Dataset ds;
    ds.root = dir_;
    ds.cameras = {"a", "b"};
    for (int f = 0; f < 3; ++f) ds.frames.push_back({f, f / 3.0, {}});
    std::filesystem::create_directories(dir_ + "/a");
    std::filesystem::create_directories(dir_ + "/b");
    WriteDatasetFile(dir_ + "/dataset.json", ds);
    Camera cam;
    cam.width = 320;
    cam.height = 240;
    cam.fx = cam.fy = 3478;
    cam.cx = 160;
    cam.cy = 120;
    TargetFieldOptions fo;
    fo.targets = 6;
    fo.neighbour_fraction = 0;
    fo.border_px = 20;
    const ObjectModel field = MakeTargetField(cam, fo);
    RenderOptions ro;
    ro.distractors = false;
    ImageRenderer renderer(ro);
    Image image;
    std::vector<TruthImagePoint> truth;
    for (int f = 0; f < 3; ++f) {
      renderer.Render(cam, Rigid3d(), {{&field, Rigid3d()}}, f, f, &image, &truth);
      WriteImage(ds.ImagePath("a", f), image);
      if (f != 1) WriteImage(ds.ImagePath("b", f), image);  // b/000001.png missing
    }
    targets_ = static_cast<int>(truth.size() / 3);
    ds_ = ds;
  }
  std::string dir_;
  Dataset ds_;
  int targets_ = 0;
};

TEST_F(DetectCommand, DetectsEveryImage) {
  const std::string out = dir_ + "/detections.csv";
  EXPECT_EQ(RunDetectArgs({"detect", dir_, "--out", out, "--quiet"}), 0);
  const auto rows = ReadDetections(out);
  // 5 images (one missing, which is not an error).
  EXPECT_EQ(static_cast<int>(rows.size()), 5 * targets_);
  EXPECT_GE(targets_, 5);
}

TEST_F(DetectCommand, BadImagesAreReportedAndTheRestIsWritten) {
  // Corrupt a/000002.png; b/000000.png gets another size, so b's frames
  // disagree (the first image of a camera fixes its size without a network).
  {
    std::ofstream(ds_.ImagePath("a", 2), std::ios::binary | std::ios::trunc)
        << "not a png";
  }
  Image small;
  small.Allocate(100, 80, 8);
  WriteImage(ds_.ImagePath("b", 0), small);
  const std::string out = dir_ + "/detections.csv";
  EXPECT_EQ(RunDetectArgs({"detect", dir_, "--out", out, "--quiet"}), 1);
  const auto rows = ReadDetections(out);
  int from_a = 0;
  for (const Detection& d : rows) from_a += d.camera == "a";
  EXPECT_EQ(from_a, 2 * targets_);  // frames 0 and 1 of a
}

TEST_F(DetectCommand, UsageErrorsExitTwo) {
  EXPECT_EQ(RunDetectArgs({"detect"}), 2);
  EXPECT_EQ(RunDetectArgs({"detect", dir_}), 2);  // no --out
  EXPECT_EQ(
      RunDetectArgs({"detect", dir_ + "/nothing", "--out", dir_ + "/x.csv", "--quiet"}),
      1);
}

}  // namespace
}  // namespace retrotrack
