// `retrotrack track` end to end on a small simulated dataset (8 frames of the
// tcp scenario, 3 cameras): from images and from a detections log alike,
// frame ranges, missing, empty, corrupt and wrongly sized images, logs that
// lack cameras or frames, TUM export and relative poses.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "apps/commands.h"
#include "modules/core/detections.h"
#include "modules/core/pose_log.h"
#include "modules/core/tum.h"
#include "modules/image/image.h"

namespace retrotrack {
namespace {

const std::string kCube = RETROTRACK_SOURCE_DIR "/calib/cube.json";
const std::string kArtefact = RETROTRACK_SOURCE_DIR "/calib/artefact.json";
constexpr int kFrames = 8;

std::string Dir() { return std::string(RETROTRACK_BINARY_DIR) + "/track_command_test"; }
std::string Sim() { return Dir() + "/sim"; }
std::string Network() { return Sim() + "/network_truth.json"; }
std::string Log() { return Dir() + "/detections.csv"; }

int RunArgs(int (*command)(int, char**), std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return command(static_cast<int>(argv.size()), argv.data());
}

// retrotrack track DATASET --network --object cube --object artefact --out OUT
// plus `extra`; stdout and stderr captured into *out, *err when given.
int Track(const std::string& dataset, const std::string& out,
          const std::vector<std::string>& extra, std::string* stdout_text = nullptr,
          std::string* stderr_text = nullptr) {
  std::vector<std::string> args = {"track",    dataset, "--network", Network(),
                                   "--object", kCube,   "--object",  kArtefact,
                                   "--out",    out};
  args.insert(args.end(), extra.begin(), extra.end());
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  const int code = RunArgs(RunTrack, args);
  const std::string o = testing::internal::GetCapturedStdout();
  const std::string e = testing::internal::GetCapturedStderr();
  if (stdout_text != nullptr) *stdout_text = o;
  if (stderr_text != nullptr) *stderr_text = e;
  return code;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Rows by (frame, object).
std::map<std::pair<int, std::string>, PoseRecord> ByFrameObject(
    const std::vector<PoseRecord>& rows) {
  std::map<std::pair<int, std::string>, PoseRecord> m;
  for (const PoseRecord& r : rows) {
    EXPECT_TRUE(m.emplace(std::make_pair(r.frame, r.object), r).second)
        << "frame " << r.frame << " " << r.object << " twice";
  }
  return m;
}

void WriteLog(const std::string& path, const std::vector<Detection>& rows) {
  DetectionsWriter writer(path);
  for (const Detection& d : rows) writer.Write(d);
  writer.Close();
}

class TrackCommand : public ::testing::Test {
 protected:
  // One dataset and its detections log for all the tests (simulating and
  // detecting are the slow part).
  static void SetUpTestSuite() {
    std::filesystem::remove_all(Dir());
    std::filesystem::create_directories(Dir());
    testing::internal::CaptureStdout();
    const int simulated = RunArgs(
        RunSimulate, {"simulate", Sim(), "--scenario", "tcp", "--frames-per-direction",
                      "1", "--positions", "1", "--repeats", "1", "--cameras", "3",
                      "--seed", "3", "--quiet"});
    testing::internal::GetCapturedStdout();
    ASSERT_EQ(simulated, 0);
    testing::internal::CaptureStdout();
    const int code =
        RunArgs(RunDetect, {"detect", Sim(), "--network", Network(), "--object", kCube,
                            "--object", kArtefact, "--out", Log(), "--quiet"});
    testing::internal::GetCapturedStdout();
    ASSERT_EQ(code, 0);
  }
};

TEST_F(TrackCommand, ImagesAndDetectionsLogGiveTheSamePoseLog) {
  const std::string from_images = Dir() + "/images.csv", from_log = Dir() + "/log.csv";
  ASSERT_EQ(Track(Sim(), from_images, {}), 0);
  ASSERT_EQ(Track(Sim(), from_log, {"--detections", Log()}), 0);
  EXPECT_EQ(ReadText(from_images), ReadText(from_log));

  // Every frame has both objects, ok, near the truth.
  const std::vector<PoseRecord> rows = ReadPoseLog(from_images);
  ASSERT_EQ(rows.size(), 2u * kFrames);
  auto truth = ByFrameObject(ReadPoseLog(Sim() + "/poses_truth.csv"));
  for (const PoseRecord& r : rows) {
    ASSERT_TRUE(r.ok()) << "frame " << r.frame << " " << r.object << ": " << r.status;
    EXPECT_EQ(r.cameras, 3);
    EXPECT_GT(r.sigma_t_mm, 0.0);
    const PoseRecord& t = truth.at({r.frame, r.object});
    // sigma_t_mm is the expected length of the error; the simulator's images
    // give errors of about that size (the commit measured 0.95 of it).
    EXPECT_LT((r.T_world_object.translation - t.T_world_object.translation).norm(),
              4.0 * r.sigma_t_mm)
        << "frame " << r.frame << " " << r.object;
    EXPECT_LT(RotationAngleDeg(r.T_world_object.rotation, t.T_world_object.rotation),
              4.0 * r.sigma_r_deg)
        << "frame " << r.frame << " " << r.object;
  }
}

TEST_F(TrackCommand, FrameRangesJoinToTheWholeRun) {
  for (const bool images : {false, true}) {
    SCOPED_TRACE(images ? "from images" : "from the log");
    std::vector<std::string> source;
    if (!images) source = {"--detections", Log()};
    const std::string whole = Dir() + "/whole.csv", first = Dir() + "/first.csv",
                      second = Dir() + "/second.csv";
    // The whole run from the log: from the images it is the same file
    // (ImagesAndDetectionsLogGiveTheSamePoseLog).
    ASSERT_EQ(Track(Sim(), whole, {"--detections", Log()}), 0);
    std::vector<std::string> a = source, b = source;
    a.insert(a.end(), {"--frames", images ? "0:2" : ":4"});
    b.insert(b.end(), {"--frames", images ? "3:" : "5:7"});
    ASSERT_EQ(Track(Sim(), first, a), 0);
    ASSERT_EQ(Track(Sim(), second, b), 0);
    const std::string tail = ReadText(second);
    ASSERT_NE(tail.find('\n'), std::string::npos);
    EXPECT_EQ(ReadText(first) + tail.substr(tail.find('\n') + 1), ReadText(whole));
    EXPECT_EQ(ReadPoseLog(first).size(), 2u * (images ? 3 : 5));
  }
}

TEST_F(TrackCommand, MissingEmptyCorruptAndWronglySizedImages) {
  const std::string damaged = Dir() + "/damaged";
  std::filesystem::remove_all(damaged);
  std::filesystem::copy(Sim(), damaged, std::filesystem::copy_options::recursive);
  const auto image = [&](const std::string& camera, int frame) {
    char name[32];
    std::snprintf(name, sizeof(name), "/%s/%06d.png", camera.c_str(), frame);
    return damaged + name;
  };
  // node2 misses frames 2 and 3; frame 5 has no image at all.
  for (int f : {2, 3}) std::filesystem::remove(image("node2", f));
  for (const char* c : {"node1", "node2", "node3"})
    std::filesystem::remove(image(c, 5));
  std::string out_text, err_text;
  const std::string missing = Dir() + "/missing.csv";
  EXPECT_EQ(Track(damaged, missing, {}, &out_text, &err_text), 0) << err_text;
  EXPECT_NE(out_text.find("19 images (5 missing, 0 unusable)"), std::string::npos)
      << out_text;

  // And node1's frame 6 garbage, node3's frame 7 of another size.
  {
    std::ofstream(image("node1", 6), std::ios::binary | std::ios::trunc) << "not a png";
  }
  Image small;
  small.Allocate(100, 80, 8);
  WriteImage(image("node3", 7), small);
  const std::string bad = Dir() + "/bad.csv";
  EXPECT_EQ(Track(damaged, bad, {}, &out_text, &err_text), 1);
  EXPECT_NE(err_text.find("frame 6, camera node1"), std::string::npos) << err_text;
  EXPECT_NE(err_text.find("frame 7, camera node3"), std::string::npos) << err_text;
  EXPECT_NE(out_text.find("17 images (5 missing, 2 unusable)"), std::string::npos)
      << out_text;

  // Every frame still has a row per object.
  for (const std::string& log : {missing, bad}) {
    SCOPED_TRACE(log);
    const std::vector<PoseRecord> rows = ReadPoseLog(log);
    ASSERT_EQ(rows.size(), 2u * kFrames);
    for (const PoseRecord& r : rows) {
      ASSERT_EQ(r.frame, static_cast<int>(&r - rows.data()) / 2);
      if (r.frame == 5) {
        EXPECT_EQ(r.status, "no_images") << r.object;
        continue;
      }
      EXPECT_TRUE(r.ok()) << "frame " << r.frame << " " << r.object << ": " << r.status;
      const bool two = r.frame == 2 || r.frame == 3 || (log == bad && r.frame >= 6);
      EXPECT_EQ(r.cameras, two ? 2 : 3) << "frame " << r.frame << " " << r.object;
    }
  }
  // Rows of frames whose images all were read are the undamaged run's.
  const std::string clean = Dir() + "/clean.csv";
  ASSERT_EQ(Track(Sim(), clean, {"--detections", Log()}), 0);
  auto reference = ByFrameObject(ReadPoseLog(clean));
  for (const PoseRecord& r : ReadPoseLog(bad)) {
    if (r.frame != 0 && r.frame != 1 && r.frame != 4) continue;
    const PoseRecord& c = reference.at({r.frame, r.object});
    EXPECT_EQ(r.T_world_object.translation, c.T_world_object.translation);
  }

  // The damaged dataset's detections log tracks to the same pose log.
  const std::string log = Dir() + "/damaged_detections.csv",
                    from_log = Dir() + "/bad_log.csv";
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  EXPECT_EQ(RunArgs(RunDetect, {"detect", damaged, "--network", Network(), "--object",
                                kCube, "--object", kArtefact, "--out", log, "--quiet"}),
            1);
  testing::internal::GetCapturedStdout();
  testing::internal::GetCapturedStderr();
  EXPECT_EQ(Track(damaged, from_log, {"--detections", log}), 0);
  EXPECT_EQ(ReadText(from_log), ReadText(bad));
}

TEST_F(TrackCommand, ALogLackingACameraOrFramesIsNotAnError) {
  // Per-node logs, node2's not given, node3's without frame 4.
  std::vector<Detection> node1, node3;
  for (const Detection& d : ReadDetections(Log())) {
    if (d.camera == "node1") node1.push_back(d);
    if (d.camera == "node3" && d.frame != 4) node3.push_back(d);
  }
  WriteLog(Dir() + "/node1.csv", node1);
  WriteLog(Dir() + "/node3.csv", node3);
  const std::string out = Dir() + "/partial.csv";
  std::string out_text, err_text;
  ASSERT_EQ(Track(Sim(), out,
                  {"--detections", Dir() + "/node1.csv", "--detections",
                   Dir() + "/node3.csv"},
                  &out_text, &err_text),
            0)
      << err_text;
  EXPECT_NE(out_text.find("15 images (9 missing, 0 unusable)"), std::string::npos)
      << out_text;
  const std::vector<PoseRecord> rows = ReadPoseLog(out);
  ASSERT_EQ(rows.size(), 2u * kFrames);
  for (const PoseRecord& r : rows) {
    EXPECT_LE(r.cameras, r.frame == 4 ? 1 : 2)
        << "frame " << r.frame << " " << r.object;
    if (r.frame != 4) {
      EXPECT_TRUE(r.ok()) << "frame " << r.frame << " " << r.object;
    }
  }
}

TEST_F(TrackCommand, TumFilesAndRelativeRowsMatchThePoseLog) {
  const std::string out = Dir() + "/relative.csv", tum = Dir() + "/tum";
  std::filesystem::remove_all(tum);
  ASSERT_EQ(Track(Sim(), out,
                  {"--detections", Log(), "--relative", "artefact:cube", "--tum", tum}),
            0);
  const std::vector<PoseRecord> rows = ReadPoseLog(out);
  ASSERT_EQ(rows.size(), 3u * kFrames);
  auto by = ByFrameObject(rows);
  for (const std::string object : {"cube", "artefact", "artefact@cube"}) {
    SCOPED_TRACE(object);
    const std::vector<TumPose> poses = ReadTumFile(tum + "/" + object + ".tum");
    std::vector<const PoseRecord*> ok;
    for (const PoseRecord& r : rows) {
      if (r.object == object && r.ok()) ok.push_back(&r);
    }
    ASSERT_EQ(poses.size(), ok.size());
    ASSERT_EQ(ok.size(), static_cast<size_t>(kFrames));
    for (size_t i = 0; i < ok.size(); ++i) {
      EXPECT_NEAR(poses[i].time, ok[i]->time, 1e-6);
      // Pose log: mm to 4 decimals; TUM: metres to 9 (read back in mm).
      EXPECT_LT(
          (poses[i].T_world_object.translation - ok[i]->T_world_object.translation)
              .norm(),
          1e-4);
      EXPECT_LT(RotationAngleDeg(poses[i].T_world_object.rotation,
                                 ok[i]->T_world_object.rotation),
                1e-6);
    }
  }
  // The file itself: metres, quaternion scalar last, as evo reads it.
  {
    std::ifstream in(tum + "/cube.tum");
    std::string comment, line;
    std::getline(in, comment);
    EXPECT_EQ(comment[0], '#');
    std::getline(in, line);
    std::istringstream fields(line);
    double v[8];
    for (double& x : v) fields >> x;
    const PoseRecord& r = by.at({0, "cube"});
    EXPECT_NEAR(v[1] * 1000.0, r.T_world_object.translation.x(), 1e-4);
    EXPECT_NEAR(v[3] * 1000.0, r.T_world_object.translation.z(), 1e-4);
    const Eigen::Quaterniond q = CanonicalQuaternion(r.T_world_object.rotation);
    EXPECT_NEAR(v[7], q.w(), 1e-8);
    EXPECT_NEAR(v[4], q.x(), 1e-8);
  }
  // artefact@cube is T_cube^-1 T_artefact of the object rows.
  for (int f = 0; f < kFrames; ++f) {
    const PoseRecord& cube = by.at({f, "cube"});
    const PoseRecord& artefact = by.at({f, "artefact"});
    const PoseRecord& relative = by.at({f, "artefact@cube"});
    ASSERT_TRUE(relative.ok());
    const Rigid3d expected = cube.T_world_object.Inverse() * artefact.T_world_object;
    // The rows' rounding (1e-4 mm, 1e-9 in the quaternion at 1 m): 1e-3 mm.
    EXPECT_LT((relative.T_world_object.translation - expected.translation).norm(), 1e-3)
        << "frame " << f;
    EXPECT_LT(RotationAngleDeg(relative.T_world_object.rotation, expected.rotation),
              1e-6)
        << "frame " << f;
    EXPECT_EQ(relative.targets, cube.targets + artefact.targets);
    // Independent errors add: the rotation's variances sum (a rotation does
    // not change the trace); the log's 4 digits leave 1e-3 of it.
    const double sigma_r = std::hypot(cube.sigma_r_deg, artefact.sigma_r_deg);
    EXPECT_NEAR(relative.sigma_r_deg, sigma_r, 1e-3 * sigma_r) << "frame " << f;
  }
}

// A frame whose images were all read but show no blob (a covered lens, the
// lights off) is too_few_targets from the images; a detections log has rows
// only for blobs, so from the log those images are missing and the frame is
// no_images (README, Limits). Everything else is the same.
TEST_F(TrackCommand, ABlankFrameIsNoImagesFromTheLogAndTooFewTargetsFromImages) {
  const std::string blank = Dir() + "/blank";
  std::filesystem::remove_all(blank);
  std::filesystem::copy(Sim(), blank, std::filesystem::copy_options::recursive);
  Image black;
  black.Allocate(2448, 2048, 8);
  std::fill(black.data8.begin(), black.data8.end(), 0);
  for (const char* c : {"node1", "node2", "node3"}) {
    WriteImage(blank + "/" + c + "/000004.png", black);
  }
  const std::string log = Dir() + "/blank_detections.csv";
  testing::internal::CaptureStdout();
  ASSERT_EQ(RunArgs(RunDetect, {"detect", blank, "--network", Network(), "--object",
                                kCube, "--object", kArtefact, "--out", log, "--quiet"}),
            0);
  testing::internal::GetCapturedStdout();
  const std::string from_images = Dir() + "/blank_images.csv",
                    from_log = Dir() + "/blank_log.csv";
  ASSERT_EQ(Track(blank, from_images, {}), 0);
  ASSERT_EQ(Track(blank, from_log, {"--detections", log}), 0);
  std::istringstream images(ReadText(from_images)), logged(ReadText(from_log));
  std::string a, b;
  int rows = 0, blank_rows = 0;
  while (std::getline(images, a)) {
    ASSERT_TRUE(std::getline(logged, b));
    ++rows;
    if (a.rfind("4,", 0) == 0) {
      ++blank_rows;
      EXPECT_NE(a.find(",too_few_targets,"), std::string::npos) << a;
      EXPECT_NE(b.find(",no_images,"), std::string::npos) << b;
    } else {
      EXPECT_EQ(a, b);
    }
  }
  EXPECT_FALSE(std::getline(logged, b));
  EXPECT_EQ(blank_rows, 2);  // the cube's and the artefact's
  EXPECT_GT(rows, 10);
}

}  // namespace
}  // namespace retrotrack
