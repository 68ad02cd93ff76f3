#include "modules/tcp/contact_frames.h"

#include <cmath>

#include <gtest/gtest.h>

#include "modules/core/errors.h"

namespace retrotrack {
namespace {

PoseRecord Row(int frame, const std::string& object, const Rigid3d& T,
               const std::string& status = "ok") {
  PoseRecord r;
  r.frame = frame;
  r.time = frame / 3.0;
  r.object = object;
  r.status = status;
  r.T_world_object = T;
  r.tags = TagsFromString("position=1;direction=" + std::to_string(frame % 3 + 1));
  return r;
}

Rigid3d Pose(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized())), t);
}

TEST(ContactFrames, RelativeTransforms) {
  const Eigen::Vector3d sphere_ref(0, 0, 95);
  const Rigid3d T_world_ref = Pose(0.3, {0, 0, 1}, {800, -40, 500});
  const Rigid3d T_world_tool = Pose(2.0, {1, 1, 0}, {850, 60, 700});
  const std::vector<PoseRecord> log = {Row(0, "cube", T_world_ref),
                                       Row(0, "artefact", T_world_tool)};
  const ContactFrameSet set =
      ExtractContactFrames(log, "log.csv", "artefact", "cube", sphere_ref);
  ASSERT_EQ(set.frames.size(), 1u);
  const ContactFrame& f = set.frames[0];
  const Eigen::Vector3d sphere_world = T_world_ref * sphere_ref;
  EXPECT_LT((f.sphere_centre_tool - T_world_tool.Inverse() * sphere_world).norm(),
            1e-12);
  // Tool origin in the sphere frame: reference axes, origin at the centre.
  const Eigen::Vector3d origin_ref = T_world_ref.Inverse() * T_world_tool.translation;
  EXPECT_LT((f.tool_origin_sphere - (origin_ref - sphere_ref)).norm(), 1e-12);
  EXPECT_LT((f.T_sphere_tool * f.sphere_centre_tool).norm(), 1e-12);
  EXPECT_EQ(TagsToString(f.tags), "position=1;direction=1");
}

TEST(ContactFrames, WithoutReferenceTheSphereFrameIsTheWorld) {
  const Rigid3d T = Pose(1.0, {0, 1, 0}, {1, 2, 3});
  const ContactFrameSet set =
      ExtractContactFrames({Row(4, "pointer", T)}, "p.csv", "pointer", "", {});
  ASSERT_EQ(set.frames.size(), 1u);
  EXPECT_LT((set.frames[0].T_sphere_tool.translation - T.translation).norm(), 1e-15);
  EXPECT_FALSE(set.has_reference());
}

TEST(ContactFrames, SkipsFramesWithoutBothPoses) {
  const Rigid3d T = Pose(0.1, {1, 0, 0}, {0, 0, 0});
  const std::vector<PoseRecord> log = {
      Row(0, "cube", T),         Row(0, "artefact", T),
      Row(1, "cube", T, "lost"), Row(1, "artefact", T),
      Row(2, "cube", T),         Row(2, "artefact", T, "too_few_targets"),
      Row(3, "artefact", T)};
  const ContactFrameSet set =
      ExtractContactFrames(log, "log.csv", "artefact", "cube", {});
  EXPECT_EQ(set.frames.size(), 1u);
  EXPECT_EQ(set.frames_in_log, 4);
  ASSERT_EQ(set.skipped.size(), 3u);
  EXPECT_EQ(set.skipped[0].reason, "reference lost");
  EXPECT_EQ(set.skipped[1].reason, "tool too_few_targets");
  EXPECT_EQ(set.skipped[2].reason, "no row for the reference");
}

TEST(ContactFrames, ToolNotInLogNamesTheObjectsThatAre) {
  const Rigid3d T;
  try {
    ExtractContactFrames({Row(0, "cube", T), Row(0, "artefact", T)}, "log.csv", "spike",
                         "cube", {});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(
        e.what(),
        "log.csv: tool 'spike' is not in the pose log (objects: artefact, cube)");
  }
  EXPECT_THROW(
      ExtractContactFrames({Row(0, "artefact", T)}, "log.csv", "artefact", "cube", {}),
      InputError);
}

TEST(ContactFrames, NanPoseAndDuplicateRowsAreErrors) {
  Rigid3d bad;
  bad.translation.x() = std::nan("");
  try {
    ExtractContactFrames({Row(7, "artefact", bad)}, "log.csv", "artefact", "", {});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("log.csv: frame 7: object 'artefact'"),
              std::string::npos);
  }
  EXPECT_THROW(ExtractContactFrames(
                   {Row(1, "artefact", Rigid3d()), Row(1, "artefact", Rigid3d())},
                   "log.csv", "artefact", "", {}),
               InputError);
}

}  // namespace
}  // namespace retrotrack
