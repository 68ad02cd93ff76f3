// Round trips and malformed-input checks of the file formats of
// ../docs/FORMATS.md: object, network, dataset, truth, detections,
// pose log, TCP report and TUM, and the limits of section 12.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "modules/core/csv.h"
#include "modules/core/dataset.h"
#include "modules/core/detections.h"
#include "modules/core/errors.h"
#include "modules/core/frame_set.h"
#include "modules/core/json_io.h"
#include "modules/core/limits.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/output_file.h"
#include "modules/core/pose_log.h"
#include "modules/core/provenance.h"
#include "modules/core/tcp_report.h"
#include "modules/core/truth.h"
#include "modules/core/tum.h"

namespace retrotrack {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A document as written, less the provenance every JSON output carries
// (checked, and then left out of comparisons of content).
json WithoutProvenance(json written) {
  EXPECT_TRUE(written.contains("provenance"));
  written.erase("provenance");
  return written;
}

// Each test gets a fresh folder, removed afterwards.
class IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ =
        fs::path(::testing::TempDir()) /
        ("retrotrack_io_" + std::string(info->test_suite_name()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  std::string WriteText(const std::string& name, const std::string& text) const {
    const std::string path = Path(name);
    std::ofstream out(path, std::ios::binary);
    out << text;
    return path;
  }

  std::string WriteJson(const std::string& name, const json& j) const {
    return WriteText(name, j.dump(2));
  }

  fs::path dir_;
};

// Runs f, expects an exception of type E whose message contains every part.
template <typename E, typename F>
void ExpectError(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no exception thrown";
  } catch (const E& e) {
    const std::string message = e.what();
    if (std::getenv("RETROTRACK_PRINT_ERRORS") != nullptr) {
      std::printf("%s\n", e.what());
    }
    for (const std::string& part : parts) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "message \"" << message << "\" lacks \"" << part << "\"";
    }
  }
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The object of spec section 2, with a second tile.
json CubeJson() {
  return json::parse(R"({
    "format": "retrotrack.object/1",
    "name": "cube",
    "targets": [
      {"name": "T1.1", "xyz": [0.0, 0.0, 40.0], "diameter": 6.0,
       "shape": "disc", "normal": [0, 0, 1]},
      {"name": "T1.2", "xyz": [10.0, 0.0, 40.0], "diameter": 6.0,
       "shape": "disc", "normal": [0, 0, 1]},
      {"name": "T2.1", "xyz": [40.0, 0.0, 0.0], "diameter": 6.0,
       "shape": "disc", "normal": [1, 0, 0]},
      {"name": "B1", "xyz": [90.0, 0.0, 0.0], "diameter": 9.0, "shape": "sphere"}
    ],
    "tiles": [
      {"code": "dot4:7", "targets": ["T1.1", "T1.2"]},
      {"code": "dot4:8", "targets": ["T2.1"]}
    ],
    "features": {
      "sphere": {"xyz": [0.0, 0.0, 95.0], "radius": 3.0},
      "tcp": {"xyz": [1.0, 2.0, 3.0]}
    },
    "body": {"box_min": [-40, -40, -40], "box_max": [40, 40, 40.5]}
  })");
}

// The network of spec section 3 with two cameras and optional keys.
json NetworkJson() {
  return json::parse(R"({
    "format": "retrotrack.network/1",
    "world": "frame of the cube at frame 0",
    "calibrated": "2026-12-01",
    "cameras": [
      {"id": "node1", "image_size": [2448, 2048], "model": "opencv",
       "fx": 3620.1, "fy": 3620.4, "cx": 1223.2, "cy": 1022.8,
       "distortion": [-0.081, 0.112, 0.0002, -0.0001, -0.02],
       "T_camera_world": {"q": [1, 0, 0, 0], "t": [0, 0, 3000]},
       "rms_px": 0.031},
      {"id": "node2", "image_size": [2448, 2048], "model": "opencv",
       "fx": 3610.0, "fy": 3611.0, "cx": 1220.0, "cy": 1020.0,
       "distortion": [0, 0, 0, 0, 0],
       "T_camera_world": {"q": [0.7071067811865476, 0, 0.7071067811865476, 0],
                          "t": [10, 20, 3000]}}
    ]
  })");
}

// As text: nlohmann::json would sort the keys of the tags.
const char kDatasetText[] = R"({
    "format": "retrotrack.dataset/1",
    "cameras": ["node1", "node2"],
    "images": "{camera}/{frame:06d}.png",
    "frames": [
      {"frame": 0, "time": 0.000, "tags": {"position": 1, "repeat": 1, "direction": 1}},
      {"frame": 1, "time": 0.333, "tags": {"position": 1, "repeat": 2, "side": "left"}},
      {"frame": 5, "time": 1.5}
    ]
  })";

json DatasetJson() { return json::parse(kDatasetText); }

json TcpJson() {
  return json::parse(R"({
    "format": "retrotrack.tcp/1",
    "tool": "artefact",
    "reference": "cube",
    "tcp": [-41.602, -174.281, -145.930],
    "sigma": [0.004, 0.004, 0.006],
    "method": "contact",
    "methods": {
      "contact": {"tcp": [-41.602, -174.281, -145.930], "sigma": [0.004, 0.004, 0.006],
                  "rms": 0.004, "used": 357, "rejected": 3},
      "paper1": {"tcp": [-41.6, -174.3, -145.9]}
    },
    "groups": [
      {"tags": {"position": 1, "repeat": 1}, "methods": {"contact": {"tcp": [1, 2, 3]}},
       "frames": 120}
    ],
    "warnings": ["none"]
  })");
}

const char kPoseLogHeader[] =
    "frame,time,object,status,x,y,z,rx,ry,rz,qw,qx,qy,qz,targets,cameras,rms_px,tags\n";
// An ok row: 90 degrees about z, quaternion and Euler angles agree.
const char kPoseLogOkRow[] =
    "0,0.000000,cube,ok,1.0,2.0,3.0,0.000000,0.000000,90.000000,"
    "0.707106781,0.000000000,0.000000000,0.707106781,18,4,0.0310,position=1\n";

// ---------------------------------------------------------------- helpers

TEST(CsvTest, FormatFixed) {
  EXPECT_EQ(FormatFixed(1.23456, 2), "1.23");
  EXPECT_EQ(FormatFixed(-1.5, 0), "-2");
  EXPECT_EQ(FormatFixed(211.4, 0), "211");
  EXPECT_EQ(FormatFixed(-0.00001, 3), "0.000");
  EXPECT_EQ(FormatFixed(std::numeric_limits<double>::quiet_NaN(), 4), "");
}

TEST(TagsTest, StringRoundTrip) {
  const Tags tags = {{"position", TagValue::Integer(1)},
                     {"side", TagValue::String("left")},
                     {"offset", TagValue::Integer(-12)}};
  const std::string text = TagsToString(tags);
  EXPECT_EQ(text, "position=1;side=left;offset=-12");
  EXPECT_EQ(TagsFromString(text), tags);
  EXPECT_TRUE(TagsFromString("").empty());
  EXPECT_EQ(TagsToString({}), "");
  const Tags parsed = TagsFromString("a=1x;b=-;c=");
  ASSERT_EQ(parsed.size(), 3u);
  EXPECT_FALSE(parsed[0].second.is_integer);
  EXPECT_FALSE(parsed[1].second.is_integer);
  EXPECT_EQ(parsed[2].second.text, "");
}

TEST(TagsTest, JsonRoundTrip) {
  const Tags tags = {{"position", TagValue::Integer(3)},
                     {"side", TagValue::String("7")}};
  const json j = TagsToJson(tags);
  EXPECT_TRUE(j["position"].is_number_integer());
  EXPECT_TRUE(j["side"].is_string());
  Tags back = TagsFromJson(j, "x.json", "tags");
  EXPECT_EQ(back, tags);
}

TEST(DatasetTest, ExpandImagePattern) {
  EXPECT_EQ(ExpandImagePattern("{camera}/{frame:06d}.png", "node1", 42),
            "node1/000042.png");
  EXPECT_EQ(ExpandImagePattern("img_{frame}_{camera}.tif", "n2", 7), "img_7_n2.tif");
  EXPECT_EQ(ExpandImagePattern("{frame:03d}", "c", 12345), "12345");
  EXPECT_EQ(ExpandImagePattern("{frame:010d}", "c", 5), "0000000005");
  Dataset dataset;
  dataset.root = "/data/run1";
  EXPECT_EQ(dataset.ImagePath("node3", 1), "/data/run1/node3/000001.png");
}

// ---------------------------------------------------------------- round trips

TEST_F(IoTest, ObjectRoundTrip) {
  const std::string path = WriteJson("cube.json", CubeJson());
  const ObjectModel cube = ReadObjectFile(path);
  ASSERT_EQ(cube.targets.size(), 4u);
  EXPECT_EQ(cube.name, "cube");
  EXPECT_EQ(cube.FindTarget("T2.1"), 2);
  EXPECT_EQ(cube.FindTarget("nope"), -1);
  EXPECT_EQ(cube.targets[3].shape, TargetShape::kSphere);
  EXPECT_EQ(cube.targets[2].normal, Eigen::Vector3d::UnitX());
  ASSERT_EQ(cube.tiles.size(), 2u);
  EXPECT_EQ(cube.tiles[0].Family(), "dot4");
  EXPECT_EQ(cube.tiles[0].Id(), 7);
  ASSERT_NE(cube.FindFeature("sphere"), nullptr);
  EXPECT_EQ(*cube.FindFeature("sphere")->radius_mm, 3.0);
  EXPECT_FALSE(cube.FindFeature("tcp")->radius_mm.has_value());
  EXPECT_EQ(cube.FindFeature("none"), nullptr);
  ASSERT_TRUE(cube.body.has_value());
  EXPECT_EQ(cube.body->box_max, Eigen::Vector3d(40, 40, 40.5));

  const std::string copy = Path("copy.json");
  WriteObjectFile(copy, cube);
  const ObjectModel again = ReadObjectFile(copy);
  ASSERT_EQ(again.targets.size(), cube.targets.size());
  for (size_t i = 0; i < cube.targets.size(); ++i) {
    EXPECT_EQ(again.targets[i].name, cube.targets[i].name);
    EXPECT_EQ(again.targets[i].xyz, cube.targets[i].xyz);
    EXPECT_EQ(again.targets[i].diameter_mm, cube.targets[i].diameter_mm);
    EXPECT_EQ(again.targets[i].shape, cube.targets[i].shape);
    EXPECT_EQ(again.targets[i].normal, cube.targets[i].normal);
  }
  ASSERT_EQ(again.tiles.size(), 2u);
  EXPECT_EQ(again.tiles[1].code, "dot4:8");
  EXPECT_EQ(again.tiles[0].targets, cube.tiles[0].targets);
  ASSERT_EQ(again.features.size(), 2u);
  EXPECT_EQ(again.features.at("tcp").xyz, Eigen::Vector3d(1, 2, 3));
  ASSERT_TRUE(again.body.has_value());
  EXPECT_EQ(again.body->box_min, cube.body->box_min);
  EXPECT_EQ(again.body->box_max, cube.body->box_max);
  EXPECT_EQ(ObjectToJson(again), ObjectToJson(cube));
}

TEST_F(IoTest, ObjectNormalisesNearlyUnitNormal) {
  json j = CubeJson();
  j["targets"][0]["normal"] = {0, 0, 1.0005};
  const ObjectModel cube = ObjectFromJson(j, "cube.json");
  EXPECT_NEAR(cube.targets[0].normal.norm(), 1.0, 1e-15);
}

TEST_F(IoTest, ObjectWithoutTilesFeaturesOrBody) {
  json j = CubeJson();
  j.erase("tiles");
  j.erase("features");
  j.erase("body");
  const ObjectModel cube = ObjectFromJson(j, "cube.json");
  EXPECT_TRUE(cube.tiles.empty());
  EXPECT_TRUE(cube.features.empty());
  EXPECT_FALSE(cube.body.has_value());
  EXPECT_FALSE(ObjectToJson(cube).contains("body"));
}

// The objects the repository ships read, and survive a rewrite unchanged.
TEST_F(IoTest, ReadsRepositoryCalibObjects) {
  for (const char* name : {"cube", "artefact"}) {
    SCOPED_TRACE(name);
    const std::string path =
        std::string(RETROTRACK_SOURCE_DIR "/calib/") + name + ".json";
    if (!fs::exists(path)) GTEST_SKIP() << path << " not there";
    const ObjectModel object = ReadObjectFile(path);
    EXPECT_EQ(object.name, name);
    EXPECT_FALSE(object.targets.empty());
    const std::string copy = Path(std::string(name) + ".json");
    WriteObjectFile(copy, object);
    EXPECT_EQ(ObjectToJson(ReadObjectFile(copy)), ObjectToJson(object));
  }
}

TEST_F(IoTest, NetworkRoundTripKeepsExtraKeys) {
  const Network network = ReadNetworkFile(WriteJson("net.json", NetworkJson()));
  ASSERT_EQ(network.cameras.size(), 2u);
  EXPECT_EQ(network.FindCamera("node2"), 1);
  EXPECT_EQ(network.FindCamera("node9"), -1);
  const Camera& c = network.cameras[0].camera;
  EXPECT_EQ(c.id, "node1");
  EXPECT_EQ(c.width, 2448);
  EXPECT_EQ(c.height, 2048);
  EXPECT_EQ(c.fx, 3620.1);
  EXPECT_EQ(c.cy, 1022.8);
  EXPECT_EQ(c.distortion[4], -0.02);
  EXPECT_EQ(network.cameras[0].T_camera_world.translation, Eigen::Vector3d(0, 0, 3000));
  EXPECT_EQ(network.cameras[0].extra.at("rms_px"), 0.031);
  EXPECT_EQ(network.extra.at("calibrated"), "2026-12-01");

  const std::string copy = Path("copy.json");
  WriteNetworkFile(copy, network);
  // The rewrite carries the same content, optional keys included.
  EXPECT_EQ(WithoutProvenance(ReadJsonFile(copy)), NetworkToJson(network));
  const Network again = ReadNetworkFile(copy);
  EXPECT_EQ(again.world, network.world);
  EXPECT_EQ(again.extra, network.extra);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(again.cameras[i].camera.Params(), network.cameras[i].camera.Params());
    EXPECT_EQ(again.cameras[i].extra, network.cameras[i].extra);
    EXPECT_LT(RotationAngleDeg(again.cameras[i].T_camera_world.rotation,
                               network.cameras[i].T_camera_world.rotation),
              1e-12);
    EXPECT_EQ(again.cameras[i].T_camera_world.translation,
              network.cameras[i].T_camera_world.translation);
  }
}

TEST_F(IoTest, TransformsAreWrittenCanonical) {
  // -q is the same rotation; files carry the one with w >= 0.
  const Rigid3d T(Eigen::Quaterniond(-0.5, 0.5, -0.5, 0.5), Eigen::Vector3d(1, 2, 3));
  const json j = TransformToJson(T);
  EXPECT_EQ(j.at("q"), json({0.5, -0.5, 0.5, -0.5}));
  EXPECT_EQ(j.at("t"), json({1.0, 2.0, 3.0}));
  const Rigid3d back = JsonReader("t.json").Transform(j, "T");
  EXPECT_LT(RotationAngleDeg(back.rotation, T.rotation), 1e-12);
}

TEST_F(IoTest, DatasetRoundTripFromFolderAndFile) {
  fs::create_directories(dir_ / "run");
  WriteText("run/dataset.json", kDatasetText);
  const Dataset dataset = ReadDataset(Path("run"));
  EXPECT_EQ(dataset.root, Path("run"));
  EXPECT_EQ(dataset.cameras, std::vector<std::string>({"node1", "node2"}));
  ASSERT_EQ(dataset.frames.size(), 3u);
  EXPECT_EQ(dataset.frames[1].frame, 1);
  EXPECT_EQ(dataset.frames[1].time, 0.333);
  EXPECT_TRUE(dataset.frames[2].tags.empty());
  // Tags keep the order of the file, not the alphabet.
  EXPECT_EQ(TagsToString(dataset.frames[0].tags), "position=1;repeat=1;direction=1");
  EXPECT_EQ(TagsToString(dataset.frames[1].tags), "position=1;repeat=2;side=left");
  EXPECT_FALSE(dataset.frames[1].tags[2].second.is_integer);
  EXPECT_EQ(dataset.ImagePath("node2", 5), Path("run") + "/node2/000005.png");

  // The same through the file's own path, with a trailing slash on the folder.
  EXPECT_EQ(ReadDataset(Path("run/dataset.json")).root, Path("run"));
  EXPECT_EQ(ReadDataset(Path("run") + "/").root, Path("run"));

  fs::create_directories(dir_ / "copy");
  WriteDatasetFile(Path("copy"), dataset);
  const Dataset again = ReadDataset(Path("copy/dataset.json"));
  EXPECT_EQ(again.root, Path("copy"));
  EXPECT_EQ(again.cameras, dataset.cameras);
  EXPECT_EQ(again.images, dataset.images);
  ASSERT_EQ(again.frames.size(), dataset.frames.size());
  for (size_t i = 0; i < again.frames.size(); ++i) {
    EXPECT_EQ(again.frames[i].frame, dataset.frames[i].frame);
    EXPECT_EQ(again.frames[i].time, dataset.frames[i].time);
    EXPECT_EQ(again.frames[i].tags, dataset.frames[i].tags);
  }
  EXPECT_EQ(DatasetToJson(again), DatasetToJson(dataset));
  // "format" leads the written file.
  EXPECT_EQ(ReadText(Path("copy/dataset.json")).find("\"format\""), 4u);
}

TEST_F(IoTest, TruthStreamingRoundTrip) {
  const Network network = NetworkFromJson(NetworkJson(), "net.json");
  std::map<std::string, ObjectModel> objects;
  objects["cube"] = ObjectFromJson(CubeJson(), "cube.json");
  json tool = CubeJson();
  tool["name"] = "artefact";
  objects["artefact"] = ObjectFromJson(tool, "tool.json");
  const TruthTcp tcp{"artefact", Eigen::Vector3d(-41.612, -174.279, -145.913)};

  const std::string path = Path("truth.json");
  std::vector<TruthPose> poses;
  std::vector<TruthImagePoint> points;
  {
    TruthWriter writer(path, network, objects, tcp);
    EXPECT_TRUE(fs::exists(path + ".points.tmp"));
    for (int frame = 0; frame < 3; ++frame) {
      TruthPose pose;
      pose.frame = frame;
      pose.T_world_object["cube"] =
          Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(
                      0.1 * frame, Eigen::Vector3d(1, 2, 3).normalized())),
                  Eigen::Vector3d(812.113 + frame, -40.221, 901.55));
      pose.T_world_object["artefact"] =
          Rigid3d(Eigen::Quaterniond(-0.5, 0.5, 0.5, 0.5), Eigen::Vector3d(1, 2, 3));
      writer.AddPose(pose);
      poses.push_back(pose);
      std::vector<TruthImagePoint> frame_points;
      for (int k = 0; k < 2; ++k) {
        TruthImagePoint p;
        p.camera = k == 0 ? "node1" : "node2";
        p.frame = frame;
        p.target = "cube/T1." + std::to_string(k + 1);
        p.u = 1022.4183217 + frame;
        p.v = 733.0917111;
        p.diameter_px = 8.41234;
        p.centroid_du = 0.0012344;
        p.centroid_dv = -0.0021111;
        p.peak_dn = 211.37;
        p.view_angle_deg = 31.416;
        frame_points.push_back(p);
      }
      writer.AddImagePoints(frame_points);
      points.insert(points.end(), frame_points.begin(), frame_points.end());
      // One target drawn too faint to be visible, in frame 1 only.
      if (frame == 1) {
        TruthImagePoint faint = frame_points[0];
        faint.target = "cube/T4.2";
        faint.peak_dn = 7.5;
        faint.view_angle_deg = 82.25;
        writer.AddFaintImagePoints({faint});
      }
    }
    writer.Close();
  }
  EXPECT_FALSE(fs::exists(path + ".points.tmp"));
  EXPECT_FALSE(fs::exists(path + ".faint.tmp"));

  // Valid JSON with the spec's layout.
  const json j = json::parse(ReadText(path));
  EXPECT_EQ(j.at("format"), "retrotrack.truth/1");
  EXPECT_EQ(j.at("image_points").size(), 6u);
  EXPECT_EQ(j.at("image_point_columns").size(), 10u);
  EXPECT_EQ(j.at("image_point_columns")[9], "view_angle_deg");
  EXPECT_EQ(j.at("network"), NetworkToJson(network));

  const Truth truth = ReadTruthFile(path);
  EXPECT_EQ(truth.network.cameras.size(), 2u);
  EXPECT_EQ(truth.network.cameras[0].extra.at("rms_px"), 0.031);
  ASSERT_EQ(truth.objects.size(), 2u);
  EXPECT_EQ(ObjectToJson(truth.objects.at("cube")), ObjectToJson(objects.at("cube")));
  ASSERT_TRUE(truth.tcp.has_value());
  EXPECT_EQ(truth.tcp->tool, "artefact");
  EXPECT_EQ(truth.tcp->xyz, tcp.xyz);
  ASSERT_EQ(truth.poses.size(), 3u);
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(truth.poses[i].frame, poses[i].frame);
    for (const auto& [name, T] : poses[i].T_world_object) {
      const Rigid3d& back = truth.poses[i].T_world_object.at(name);
      EXPECT_LT(RotationAngleDeg(back.rotation, T.rotation), 1e-12);
      EXPECT_EQ(back.translation, T.translation);
    }
  }
  ASSERT_EQ(truth.faint_image_points.size(), 1u);
  EXPECT_EQ(truth.faint_image_points[0].target, "cube/T4.2");
  EXPECT_EQ(truth.faint_image_points[0].frame, 1);
  EXPECT_NEAR(truth.faint_image_points[0].peak_dn, 7.5, 0.05);
  EXPECT_NEAR(truth.faint_image_points[0].view_angle_deg, 82.25, 0.005);
  ASSERT_EQ(truth.image_points.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const TruthImagePoint& a = truth.image_points[i];
    const TruthImagePoint& b = points[i];
    EXPECT_EQ(a.camera, b.camera);
    EXPECT_EQ(a.frame, b.frame);
    EXPECT_EQ(a.target, b.target);
    EXPECT_NEAR(a.u, b.u, 0.5e-6);
    EXPECT_NEAR(a.v, b.v, 0.5e-6);
    EXPECT_NEAR(a.diameter_px, b.diameter_px, 0.5e-3);
    EXPECT_NEAR(a.centroid_du, b.centroid_du, 0.5e-6);
    EXPECT_NEAR(a.centroid_dv, b.centroid_dv, 0.5e-6);
    EXPECT_NEAR(a.peak_dn, b.peak_dn, 0.05);
    EXPECT_NEAR(a.view_angle_deg, b.view_angle_deg, 0.005);
  }
  // Rows are printed to fixed decimals.
  EXPECT_NE(ReadText(path).find(
                "[\"node1\", 0, \"cube/T1.1\", 1022.418322, 733.091711, 8.412, "
                "0.001234, -0.002111, 211.4, 31.42]"),
            std::string::npos);
}

TEST_F(IoTest, TruthWithoutPointsOrTcp) {
  const std::string path = Path("truth.json");
  {
    TruthWriter writer(path, NetworkFromJson(NetworkJson(), "net.json"), {},
                       std::nullopt);
    writer.Close();
    writer.Close();  // a second Close does nothing
  }
  const Truth truth = ReadTruthFile(path);
  EXPECT_TRUE(truth.poses.empty());
  EXPECT_TRUE(truth.image_points.empty());
  EXPECT_FALSE(truth.tcp.has_value());
}

TEST_F(IoTest, TruthWriterNotClosedKeepsAReadablePartialFile) {
  // Destroyed unclosed (an interrupted simulation): nothing under the final
  // name, and the partial file is a whole document with the frames so far.
  const std::string path = Path("truth.json");
  {
    TruthWriter writer(path, NetworkFromJson(NetworkJson(), "net.json"), {},
                       std::nullopt);
    writer.AddPose(TruthPose{4, {}});
    TruthImagePoint p;
    p.camera = "node1";
    p.target = "cube/T1.1";
    writer.AddImagePoints({p});
  }
  EXPECT_FALSE(fs::exists(path + ".points.tmp"));
  EXPECT_FALSE(fs::exists(path));
  const Truth truth = ReadTruthFile(PartialPath(path));
  ASSERT_EQ(truth.poses.size(), 1u);
  EXPECT_EQ(truth.poses[0].frame, 4);
  EXPECT_EQ(truth.image_points.size(), 1u);
}

TEST_F(IoTest, TruthReadsRowsWithOnlyTheSpecValues) {
  const std::string path = Path("truth.json");
  TruthWriter(path, NetworkFromJson(NetworkJson(), "net.json"), {}, std::nullopt)
      .Close();
  json j = ReadJsonFile(path);
  j.erase("image_point_columns");
  j["image_points"] =
      json::parse(R"([["node1", 0, "cube/T1.1", 1022.4183, 733.0917, 8.4]])");
  const Truth truth = ReadTruthFile(WriteJson("short.json", j));
  ASSERT_EQ(truth.image_points.size(), 1u);
  EXPECT_EQ(truth.image_points[0].u, 1022.4183);
  EXPECT_EQ(truth.image_points[0].peak_dn, 0.0);
}

TEST_F(IoTest, DetectionsRoundTrip) {
  const std::string path = Path("detections.csv");
  std::vector<Detection> written;
  {
    DetectionsWriter writer(path);
    Detection d;
    d.camera = "node1";
    d.frame = 0;
    d.u = 1022.41834;
    d.v = 733.09171;
    d.name = "cube/T1.3";
    d.diameter_px = 8.414;
    d.peak = 211.4;
    d.quality = 0.9812;
    d.sigma_px = 0.01234;
    d.major_px = 4.321;
    d.minor_px = 4.019;
    d.angle_deg = -12.34;
    writer.Write(d);
    written.push_back(d);
    d.name = "";
    d.frame = 3;
    d.sigma_px = std::numeric_limits<double>::quiet_NaN();
    d.deblended = true;
    writer.Write(d);
    written.push_back(d);
    writer.Close();
  }
  const std::string text = ReadText(path);
  EXPECT_EQ(text.substr(0, text.find('\n')),
            "camera,frame,u,v,name,diameter_px,peak,quality,sigma_px,major_px,"
            "minor_px,angle_deg,deblended");
  EXPECT_NE(text.find("node1,0,1022.4183,733.0917,cube/T1.3,8.41,211,0.981,0.0123,4.32,"
                      "4.02,-12.3,0\n"),
            std::string::npos);
  const std::vector<Detection> read = ReadDetections(path);
  ASSERT_EQ(read.size(), 2u);
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].camera, written[i].camera);
    EXPECT_EQ(read[i].frame, written[i].frame);
    EXPECT_EQ(read[i].name, written[i].name);
    EXPECT_NEAR(read[i].u, written[i].u, 0.5e-4);
    EXPECT_NEAR(read[i].v, written[i].v, 0.5e-4);
    EXPECT_NEAR(read[i].diameter_px, written[i].diameter_px, 0.005);
    EXPECT_NEAR(read[i].peak, written[i].peak, 0.5);
    EXPECT_NEAR(read[i].quality, written[i].quality, 0.0005);
    EXPECT_NEAR(read[i].major_px, written[i].major_px, 0.005);
    EXPECT_NEAR(read[i].minor_px, written[i].minor_px, 0.005);
    EXPECT_NEAR(read[i].angle_deg, written[i].angle_deg, 0.05);
    EXPECT_EQ(read[i].deblended, written[i].deblended);
  }
  EXPECT_NEAR(read[0].sigma_px, written[0].sigma_px, 0.5e-4);
  EXPECT_TRUE(std::isnan(read[1].sigma_px));
}

TEST_F(IoTest, DetectionsReadsSpecExample) {
  const std::string path = WriteText("detections.csv",
                                     "camera,frame,u,v,name,diameter_px,peak,quality\n"
                                     "node1,0,1022.4183,733.0917,T1.3,8.41,211,0.98\n"
                                     "node1,0,1400.0021,290.5540,,7.90,180,0.95\n");
  const std::vector<Detection> read = ReadDetections(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].name, "T1.3");
  EXPECT_EQ(read[1].name, "");
  EXPECT_EQ(read[1].u, 1400.0021);
  EXPECT_EQ(read[1].sigma_px, 0.0);  // column absent: the default
}

TEST_F(IoTest, PoseLogRoundTrip) {
  const std::string path = Path("poses.csv");
  std::vector<PoseRecord> written;
  {
    PoseLogWriter writer(path);
    PoseRecord r;
    r.frame = 0;
    r.time = 0.0;
    r.object = "cube";
    r.T_world_object =
        Rigid3d(Eigen::Quaterniond(RotationFromEulerXyzDeg(0.512, -1.003, 44.87)),
                Eigen::Vector3d(812.113, -40.221, 901.55));
    r.targets = 18;
    r.cameras = 4;
    r.rms_px = 0.031;
    r.sigma_t_mm = 0.004873;
    r.sigma_r_deg = 0.0031;
    r.tags = {{"position", TagValue::Integer(1)},
              {"repeat", TagValue::Integer(1)},
              {"direction", TagValue::Integer(1)}};
    writer.Write(r);
    written.push_back(r);
    PoseRecord lost = r;
    lost.object = "artefact";
    lost.status = "lost";
    lost.targets = 0;
    lost.cameras = 0;
    lost.rms_px = std::numeric_limits<double>::quiet_NaN();
    writer.Write(lost);
    written.push_back(lost);
    PoseRecord next = r;
    next.frame = 1;
    next.time = 0.333;
    next.tags.clear();
    next.sigma_t_mm = std::numeric_limits<double>::quiet_NaN();  // not given
    // w < 0 is written as the canonical -q.
    next.T_world_object.rotation = Eigen::Quaterniond(-0.5, 0.5, -0.5, 0.5);
    writer.Write(next);
    written.push_back(next);
    writer.Close();
  }
  const std::string text = ReadText(path);
  // The spec's columns, then the uncertainty (spec section 7).
  EXPECT_EQ(text.substr(0, text.find('\n') + 1),
            std::string(kPoseLogHeader, sizeof(kPoseLogHeader) - 2) +
                ",sigma_t_mm,sigma_r_deg\n");
  EXPECT_NE(text.find("\n0,0.000000,artefact,lost,,,,,,,,,,,0,0,,"
                      "position=1;repeat=1;direction=1,,\n"),
            std::string::npos);
  EXPECT_NE(text.find("position=1;repeat=1;direction=1,0.004873,0.0031\n"),
            std::string::npos);
  EXPECT_NE(
      text.find("0,0.000000,cube,ok,812.1130,-40.2210,901.5500,0.512000,-1.003000,"
                "44.870000,"),
      std::string::npos);
  EXPECT_NE(
      text.find(
          ",0.500000000,-0.500000000,0.500000000,-0.500000000,18,4,0.0310,,,0.0031\n"),
      std::string::npos);

  const std::vector<PoseRecord> read = ReadPoseLog(path);
  ASSERT_EQ(read.size(), 3u);
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].frame, written[i].frame);
    EXPECT_EQ(read[i].time, written[i].time);
    EXPECT_EQ(read[i].object, written[i].object);
    EXPECT_EQ(read[i].status, written[i].status);
    EXPECT_EQ(read[i].targets, written[i].targets);
    EXPECT_EQ(read[i].cameras, written[i].cameras);
    EXPECT_EQ(read[i].tags, written[i].tags);
    if (std::isnan(written[i].rms_px)) {
      EXPECT_TRUE(std::isnan(read[i].rms_px));
    } else {
      EXPECT_NEAR(read[i].rms_px, written[i].rms_px, 0.5e-4);
    }
    if (!read[i].ok()) continue;
    for (const auto& [r, w] :
         {std::make_pair(read[i].sigma_t_mm, written[i].sigma_t_mm),
          std::make_pair(read[i].sigma_r_deg, written[i].sigma_r_deg)}) {
      if (std::isnan(w)) {
        EXPECT_TRUE(std::isnan(r));
      } else {
        EXPECT_NEAR(r, w, 1e-4 * w);  // four significant digits
      }
    }
    EXPECT_LT(RotationAngleDeg(read[i].T_world_object.rotation,
                               written[i].T_world_object.rotation),
              1e-6);
    EXPECT_LT(
        (read[i].T_world_object.translation - written[i].T_world_object.translation)
            .cwiseAbs()
            .maxCoeff(),
        0.5e-4);
  }
}

TEST_F(IoTest, PoseLogWithEulerAnglesOnly) {
  const std::string path = WriteText("poses.csv",
                                     "frame,time,object,status,x,y,z,rx,ry,rz\n"
                                     "3,0.1,cube,ok,1,2,3,0,0,90\n"
                                     "4,0.2,cube,no_images,,,,,,\n");
  const std::vector<PoseRecord> read = ReadPoseLog(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_NEAR(read[0].T_world_object.rotation.z(), std::sqrt(0.5), 1e-12);
  EXPECT_EQ(read[0].targets, 0);
  EXPECT_TRUE(read[0].tags.empty());
  EXPECT_EQ(read[1].status, "no_images");
  EXPECT_FALSE(read[1].ok());
}

// The real pivot recording (testdata/pivot) reads with its empty columns,
// and its first pose is the first matrix of the original files.
TEST(PivotData, ReadsRealPoseLog) {
  const std::string dir = RETROTRACK_SOURCE_DIR "/testdata/pivot";
  const std::vector<PoseRecord> poses = ReadPoseLog(dir + "/poses.csv");
  ASSERT_EQ(poses.size(), 1151u);
  EXPECT_EQ(poses[0].object, "pointer");
  EXPECT_TRUE(poses[0].ok());
  EXPECT_EQ(poses[0].targets, 0);
  EXPECT_TRUE(std::isnan(poses[0].rms_px));
  EXPECT_TRUE(poses[0].tags.empty());
  EXPECT_EQ(poses.back().frame, 1150);
  EXPECT_NEAR(poses.back().time, 53.819078, 1e-9);

  std::ifstream in(dir + "/matrices.txt");
  ASSERT_TRUE(in.good());
  std::string comment;
  std::getline(in, comment);
  ASSERT_EQ(comment[0], '#');
  Eigen::Matrix4d expected;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) in >> expected(r, c);
  }
  ASSERT_TRUE(in.good());
  const Eigen::Matrix4d actual = poses[0].T_world_object.ToMatrix();
  EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-6) << "actual\n"
                                                             << actual << "\nexpected\n"
                                                             << expected;
}

TEST_F(IoTest, TcpReportRoundTrip) {
  const TcpReport report = ReadTcpReport(WriteJson("tcp.json", TcpJson()));
  EXPECT_EQ(report.tool, "artefact");
  EXPECT_EQ(report.reference, "cube");
  EXPECT_EQ(report.tcp, Eigen::Vector3d(-41.602, -174.281, -145.930));
  ASSERT_TRUE(report.sigma.has_value());
  EXPECT_EQ(report.method, "contact");
  ASSERT_EQ(report.methods.size(), 2u);
  const TcpMethodResult& contact = report.methods.at("contact");
  EXPECT_EQ(contact.extra.at("used"), 357);
  EXPECT_EQ(contact.extra.at("rms"), 0.004);
  EXPECT_FALSE(contact.extra.contains("tcp"));
  EXPECT_FALSE(report.methods.at("paper1").sigma.has_value());
  ASSERT_EQ(report.groups.size(), 1u);
  EXPECT_EQ(TagsToString(report.groups[0].tags), "position=1;repeat=1");
  EXPECT_EQ(report.groups[0].methods.at("contact").tcp, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(report.groups[0].extra.at("frames"), 120);
  EXPECT_FALSE(report.pivot.has_value());
  EXPECT_EQ(report.extra.at("warnings")[0], "none");

  // Written and read again: the same document.
  const std::string copy = Path("copy.json");
  WriteTcpReport(copy, report);
  EXPECT_EQ(WithoutProvenance(ReadJsonFile(copy)), TcpJson());

  // Without a reference, with a pivot.
  TcpReport pivot;
  pivot.tool = "pointer";
  pivot.tcp = Eigen::Vector3d(1, 2, 3);
  pivot.method = "pivot";
  pivot.methods["pivot"].tcp = pivot.tcp;
  pivot.pivot = Eigen::Vector3d(-10, 20.5, 1e-3);
  WriteTcpReport(copy, pivot);
  const json j = ReadJsonFile(copy);
  EXPECT_FALSE(j.contains("reference"));
  EXPECT_FALSE(j.contains("sigma"));
  const TcpReport again = ReadTcpReport(copy);
  EXPECT_EQ(again.reference, "");
  ASSERT_TRUE(again.pivot.has_value());
  EXPECT_EQ(*again.pivot, *pivot.pivot);
  EXPECT_TRUE(again.groups.empty());
}

// ---------------------------------------------------------------- malformed

TEST_F(IoTest, ObjectUnknownFormatVersion) {
  json j = CubeJson();
  j["format"] = "retrotrack.object/2";
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>(
      [&] { ReadObjectFile(path); },
      {"cube.json: format:", "retrotrack.object/2", "unknown format"});
}

TEST_F(IoTest, ObjectMissingFormat) {
  json j = CubeJson();
  j.erase("format");
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: format: missing key"});
}

TEST_F(IoTest, NetworkFileWithAnotherFormat) {
  // An object file given where a network is expected.
  const std::string path = WriteJson("cube.json", CubeJson());
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"cube.json: format:", "retrotrack.network/1"});
}

TEST_F(IoTest, ObjectMissingKey) {
  json j = CubeJson();
  j["targets"][1].erase("xyz");
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: targets[1].xyz: missing key"});
}

TEST_F(IoTest, ObjectWrongType) {
  json j = CubeJson();
  j["targets"][0]["diameter"] = "6 mm";
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>(
      [&] { ReadObjectFile(path); },
      {"cube.json: targets[0].diameter: expected a number, got string"});
}

TEST_F(IoTest, ObjectNullForNumber) {
  // A NaN written by a JSON library arrives as null.
  json j = CubeJson();
  j["targets"][2]["xyz"][1] = nullptr;
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>(
      [&] { ReadObjectFile(path); },
      {"cube.json: targets[2].xyz[1]: expected a number, got null"});
}

TEST_F(IoTest, ObjectNanInMemory) {
  json j = CubeJson();
  j["features"]["sphere"]["radius"] = std::numeric_limits<double>::quiet_NaN();
  ExpectError<FormatError>([&] { ObjectFromJson(j, "cube.json"); },
                           {"cube.json: features.sphere.radius:", "finite"});
}

TEST_F(IoTest, ObjectNanLiteralIsNotJson) {
  std::string text = CubeJson().dump(2);
  text.replace(text.find("40.0"), 4, "NaN");
  const std::string path = WriteText("cube.json", text);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: not valid JSON", "line"});
}

TEST_F(IoTest, ObjectDuplicateTargetNames) {
  json j = CubeJson();
  j["targets"][2]["name"] = "T1.1";
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: targets[2].name:", "duplicate", "T1.1"});
}

TEST_F(IoTest, ObjectTileNamesMissingTarget) {
  json j = CubeJson();
  j["tiles"][1]["targets"] = {"T2.1", "T9.9"};
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>(
      [&] { ReadObjectFile(path); },
      {"cube.json: tiles[1].targets[1]:", "missing target", "T9.9"});
}

TEST_F(IoTest, ObjectDuplicateCode) {
  json j = CubeJson();
  j["tiles"][1]["code"] = "dot4:7";
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: tiles[1].code:", "duplicate code", "dot4:7"});
}

TEST_F(IoTest, ObjectMalformedCode) {
  for (const char* code : {"dot4-7", "dot4:", ":7", "dot4:x", "dot4:7.5", "dot4:-1"}) {
    SCOPED_TRACE(code);
    json j = CubeJson();
    j["tiles"][0]["code"] = code;
    const std::string path = WriteJson("cube.json", j);
    ExpectError<FormatError>([&] { ReadObjectFile(path); },
                             {"cube.json: tiles[0].code:", "family:integer"});
  }
}

TEST_F(IoTest, ObjectNonPositiveDiameter) {
  json j = CubeJson();
  j["targets"][3]["diameter"] = 0.0;
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: targets[3].diameter:", "positive"});
}

TEST_F(IoTest, ObjectNormalNotUnit) {
  json j = CubeJson();
  j["targets"][1]["normal"] = {0, 0, 2};
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: targets[1].normal:", "unit"});
}

TEST_F(IoTest, ObjectUnknownShape) {
  json j = CubeJson();
  j["targets"][0]["shape"] = "cube";
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: targets[0].shape:", "unknown shape"});
}

TEST_F(IoTest, ObjectDiscWithoutNormal) {
  json j = CubeJson();
  j["targets"][0].erase("normal");
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: targets[0].normal: missing key"});
}

TEST_F(IoTest, ObjectFeatureRadiusNotPositive) {
  json j = CubeJson();
  j["features"]["sphere"]["radius"] = -3.0;
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: features.sphere.radius:", "positive"});
}

TEST_F(IoTest, ObjectEmptyBodyBox) {
  json j = CubeJson();
  j["body"]["box_max"][1] = -40;
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: body.box_max:", "box_min"});
}

TEST_F(IoTest, ObjectTargetNameWithSlash) {
  json j = CubeJson();
  j["targets"][0]["name"] = "cube/T1.1";
  const std::string path = WriteJson("cube.json", j);
  ExpectError<FormatError>([&] { ReadObjectFile(path); },
                           {"cube.json: targets[0].name:", "'/'"});
}

TEST_F(IoTest, NetworkWrongType) {
  json j = NetworkJson();
  j["cameras"][1]["fx"] = "3610";
  const std::string path = WriteJson("net.json", j);
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"net.json: cameras[1].fx: expected a number, got string"});
}

TEST_F(IoTest, NetworkNonUnitQuaternion) {
  json j = NetworkJson();
  j["cameras"][0]["T_camera_world"]["q"] = {1, 0, 0.01, 0};
  const std::string path = WriteJson("net.json", j);
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"net.json: cameras[0].T_camera_world.q:", "not unit"});
}

TEST_F(IoTest, NetworkBadImageSize) {
  const json bad_sizes[] = {{2448},     {2448, 2048, 1}, {2448, 0},
                            {2448, -5}, {2448.5, 2048},  "2448x2048"};
  for (const json& size : bad_sizes) {
    SCOPED_TRACE(size.dump());
    json j = NetworkJson();
    j["cameras"][1]["image_size"] = size;
    const std::string path = WriteJson("net.json", j);
    ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                             {"net.json: cameras[1].image_size"});
  }
}

TEST_F(IoTest, NetworkUnknownModel) {
  json j = NetworkJson();
  j["cameras"][0]["model"] = "fisheye";
  const std::string path = WriteJson("net.json", j);
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"net.json: cameras[0].model:", "fisheye", "opencv"});
}

TEST_F(IoTest, NetworkDistortionNotAnOpenCvList) {
  json j = NetworkJson();
  j["cameras"][0]["distortion"] = {0.1, 0.2, 0.0, 0.0};
  const std::string path = WriteJson("net.json", j);
  ExpectError<FormatError>(
      [&] { ReadNetworkFile(path); },
      {"net.json: cameras[0].distortion:", "5, 8, 12 or 14 numbers"});
  j["cameras"][0]["distortion"] = std::vector<double>(9, 0.0);
  WriteJson("net.json", j);
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"net.json: cameras[0].distortion:", "got [0.0,0.0"});
  j["cameras"][0]["distortion"] = {0.1, 0.2, 0.0, 0.0, true};
  WriteJson("net.json", j);
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"net.json: cameras[0].distortion[4]: expected a number"});
}

// OpenCV's longer lists (spec section 1) are read and written at their
// length.
TEST_F(IoTest, NetworkLongerDistortionListsRoundTrip) {
  for (const int n : {8, 12, 14}) {
    json j = NetworkJson();
    std::vector<double> dist(n);
    for (int i = 0; i < n; ++i) dist[i] = 0.001 * (i + 1);
    j["cameras"][0]["distortion"] = dist;
    const Network network = ReadNetworkFile(WriteJson("net.json", j));
    const Camera& c = network.cameras[0].camera;
    EXPECT_EQ(c.num_distortion, n);
    EXPECT_EQ(c.NumParams(), 4 + n);
    for (int i = 0; i < n; ++i) EXPECT_EQ(c.distortion[i], dist[i]);
    for (int i = n; i < Camera::kMaxDistortion; ++i) EXPECT_EQ(c.distortion[i], 0.0);
    EXPECT_EQ(network.cameras[1].camera.num_distortion, 5);
    const json out = NetworkToJson(network);
    EXPECT_EQ(out["cameras"][0]["distortion"].get<std::vector<double>>(), dist);
    EXPECT_EQ(out["cameras"][1]["distortion"].size(), 5u);
  }
}

TEST_F(IoTest, NetworkDuplicateCameraIds) {
  json j = NetworkJson();
  j["cameras"][1]["id"] = "node1";
  const std::string path = WriteJson("net.json", j);
  ExpectError<FormatError>(
      [&] { ReadNetworkFile(path); },
      {"net.json: cameras[1].id:", "duplicate camera id", "node1"});
}

TEST_F(IoTest, NetworkMissingTransform) {
  json j = NetworkJson();
  j["cameras"][1]["T_camera_world"].erase("t");
  const std::string path = WriteJson("net.json", j);
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"net.json: cameras[1].T_camera_world.t: missing key"});
}

TEST_F(IoTest, TruncatedJson) {
  const std::string text = NetworkJson().dump(2);
  const std::string path = WriteText("net.json", text.substr(0, text.size() / 2));
  ExpectError<FormatError>([&] { ReadNetworkFile(path); },
                           {"net.json: not valid JSON"});
}

TEST_F(IoTest, MissingJsonFile) {
  const std::string path = Path("none.json");
  ExpectError<IoError>([&] { ReadObjectFile(path); }, {"none.json: cannot open"});
}

TEST_F(IoTest, DatasetFolderWithoutDatasetJson) {
  fs::create_directories(dir_ / "empty");
  ExpectError<IoError>([&] { ReadDataset(Path("empty")); },
                       {Path("empty") + "/dataset.json", "cannot open"});
}

TEST_F(IoTest, DatasetBadImagePlaceholder) {
  for (const char* pattern : {"{camera}/{frame:6d}.png", "{cam}/{frame:06d}.png",
                              "{camera}/{frame:06d.png", "{camera}/{frame}}.png"}) {
    SCOPED_TRACE(pattern);
    json j = DatasetJson();
    j["images"] = pattern;
    const std::string path = WriteJson("dataset.json", j);
    ExpectError<FormatError>([&] { ReadDataset(path); },
                             {"dataset.json: images:", "image pattern"});
  }
}

TEST_F(IoTest, DatasetPatternWithoutFrame) {
  json j = DatasetJson();
  j["images"] = "{camera}/image.png";
  const std::string path = WriteJson("dataset.json", j);
  ExpectError<FormatError>([&] { ReadDataset(path); },
                           {"dataset.json: images:", "{frame}"});
}

TEST(DatasetTest, CameraIdsThatLeaveTheirFolderAreRefused) {
  for (const std::string id : {"..", ".", "../x", "a/b", "a\\b"}) {
    const nlohmann::json j = {{"format", "retrotrack.dataset/1"},
                              {"cameras", {"node1", id}},
                              {"images", "{camera}/{frame:06d}.png"},
                              {"frames", nlohmann::json::array()}};
    ExpectError<FormatError>([&] { DatasetFromJson(j, "ds.json"); },
                             {"ds.json", "cameras[1]", "name"});
  }
}

TEST(DatasetTest, ExpandImagePatternRejectsUnknownPlaceholder) {
  ExpectError<FormatError>([] { ExpandImagePattern("{camera}/{index}.png", "n", 1); },
                           {"{camera}/{index}.png", "{index}"});
}

TEST_F(IoTest, DatasetFramesNotIncreasing) {
  json j = DatasetJson();
  j["frames"][2]["frame"] = 1;
  const std::string path = WriteJson("dataset.json", j);
  ExpectError<FormatError>([&] { ReadDataset(path); },
                           {"dataset.json: frames[2].frame:", "strictly increasing"});
}

TEST_F(IoTest, DatasetDuplicateCamera) {
  json j = DatasetJson();
  j["cameras"] = {"node1", "node2", "node1"};
  const std::string path = WriteJson("dataset.json", j);
  ExpectError<FormatError>([&] { ReadDataset(path); },
                           {"dataset.json: cameras[2]:", "duplicate camera"});
}

TEST_F(IoTest, DatasetBadTagValue) {
  for (const json& value : {json(1.5), json(true), json({1, 2}), json("a;b")}) {
    SCOPED_TRACE(value.dump());
    json j = DatasetJson();
    j["frames"][1]["tags"]["repeat"] = value;
    const std::string path = WriteJson("dataset.json", j);
    ExpectError<FormatError>([&] { ReadDataset(path); },
                             {"dataset.json: frames[1].tags.repeat:"});
  }
}

TEST_F(IoTest, DatasetMissingTime) {
  json j = DatasetJson();
  j["frames"][0].erase("time");
  const std::string path = WriteJson("dataset.json", j);
  ExpectError<FormatError>([&] { ReadDataset(path); },
                           {"dataset.json: frames[0].time: missing key"});
}

TEST_F(IoTest, PoseLogMissingColumn) {
  const std::string path =
      WriteText("poses.csv",
                "frame,time,object,status,x,y,z,rx,ry,rz,qw,qx,qz,targets\n"
                "0,0.0,cube,ok,1,2,3,0,0,0,1,0,0,4\n");
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 1: column qy:", "missing"});
}

TEST_F(IoTest, PoseLogMissingTimeColumn) {
  const std::string path = WriteText("poses.csv",
                                     "frame,object,status,x,y,z,rx,ry,rz\n"
                                     "0,cube,ok,1,2,3,0,0,0\n");
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 1: column time:"});
}

TEST_F(IoTest, PoseLogNonNumericField) {
  std::string row = kPoseLogOkRow;
  row.replace(row.find(",2.0,"), 5, ",2.0mm,");
  const std::string path =
      WriteText("poses.csv", kPoseLogHeader + std::string(kPoseLogOkRow) + row);
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 3: column y:", "2.0mm"});
}

TEST_F(IoTest, PoseLogNanInOkRow) {
  std::string row = kPoseLogOkRow;
  row.replace(row.find(",1.0,"), 5, ",nan,");
  const std::string path = WriteText("poses.csv", kPoseLogHeader + row);
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 2: column x:", "finite"});
}

TEST_F(IoTest, PoseLogEmptyPoseInOkRow) {
  const std::string path =
      WriteText("poses.csv", std::string(kPoseLogHeader) +
                                 "0,0.0,cube,ok,,,,,,,,,,,0,0,,position=1\n");
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 2: column x:"});
}

TEST_F(IoTest, PoseLogNonUnitQuaternion) {
  std::string row = kPoseLogOkRow;
  row.replace(row.find("0.707106781,0.000000000"), 23, "0.717106781,0.000000000");
  const std::string path = WriteText("poses.csv", kPoseLogHeader + row);
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 2: column qw:", "not unit"});
}

TEST_F(IoTest, PoseLogEulerDisagreesWithQuaternion) {
  std::string row = kPoseLogOkRow;
  row.replace(row.find("90.000000"), 9, "92.000000");
  const std::string path = WriteText("poses.csv", kPoseLogHeader + row);
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 2: column rx:", "disagree"});
}

TEST_F(IoTest, PoseLogReadsTheSpecExample) {
  // The rows of spec section 7, quaternion printed to four decimals.
  const std::string path = WriteText(
      "poses.csv",
      "frame,time,object,status,x,y,z,rx,ry,rz,qw,qx,qy,qz,targets,cameras,rms_px,"
      "tags\n"
      "0,0.000,cube,ok,812.113,-40.221,901.550,0.512,-1.003,44.870,0.9238,0.0031,-0."
      "0091,"
      "0.3826,18,4,0.031,position=1;repeat=1;direction=1\n"
      "0,0.000,artefact,lost,,,,,,,,,,,0,0,,position=1;repeat=1;direction=1\n");
  const auto records = ReadPoseLog(path);
  ASSERT_EQ(records.size(), 2u);
  EXPECT_TRUE(records[0].ok());
  EXPECT_NEAR(records[0].T_world_object.rotation.norm(), 1.0, 1e-12);
  EXPECT_EQ(records[1].status, "lost");
  EXPECT_EQ(records[0].targets, 18);
}

TEST_F(IoTest, PoseLogBadTags) {
  std::string row = kPoseLogOkRow;
  row.replace(row.find("position=1"), 10, "position");
  const std::string path = WriteText("poses.csv", kPoseLogHeader + row);
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 2: column tags:", "key=value"});
}

TEST_F(IoTest, PoseLogNonIntegerTargets) {
  std::string row = kPoseLogOkRow;
  row.replace(row.find(",18,"), 4, ",1.5,");
  const std::string path = WriteText("poses.csv", kPoseLogHeader + row);
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 2: column targets:", "integer"});
}

TEST_F(IoTest, CsvRowWithWrongFieldCount) {
  const std::string path =
      WriteText("poses.csv", std::string(kPoseLogHeader) + kPoseLogOkRow +
                                 "1,0.1,cube,lost,,,,,,,,,,,0,0,\n");
  ExpectError<FormatError>([&] { ReadPoseLog(path); },
                           {"poses.csv: line 3:", "expected 18 fields", "got 17"});
}

TEST_F(IoTest, CsvEmptyFile) {
  const std::string path = WriteText("detections.csv", "");
  ExpectError<FormatError>([&] { ReadDetections(path); },
                           {"detections.csv: line 1:", "header"});
}

TEST_F(IoTest, CsvMissingFile) {
  const std::string path = Path("none.csv");
  ExpectError<IoError>([&] { ReadPoseLog(path); }, {"none.csv: cannot open"});
}

TEST_F(IoTest, DetectionsMissingColumn) {
  const std::string path = WriteText("detections.csv",
                                     "camera,frame,u,name,diameter_px,peak,quality\n"
                                     "node1,0,1022.4183,T1.3,8.41,211,0.98\n");
  ExpectError<FormatError>([&] { ReadDetections(path); },
                           {"detections.csv: line 1: column v:"});
}

TEST_F(IoTest, DetectionsNonNumericCoordinate) {
  const std::string path = WriteText("detections.csv",
                                     "camera,frame,u,v,name,diameter_px,peak,quality\n"
                                     "node1,0,1022.4183,733.0917,T1.3,8.41,211,0.98\n"
                                     "node1,1,1022.4183,abc,T1.3,8.41,211,0.98\n");
  ExpectError<FormatError>([&] { ReadDetections(path); },
                           {"detections.csv: line 3: column v:", "abc"});
}

TEST_F(IoTest, DetectionsNonIntegerFrame) {
  const std::string path =
      WriteText("detections.csv",
                "camera,frame,u,v,name,diameter_px,peak,quality\n"
                "node1,zero,1022.4183,733.0917,T1.3,8.41,211,0.98\n");
  ExpectError<FormatError>([&] { ReadDetections(path); },
                           {"detections.csv: line 2: column frame:"});
}

TEST_F(IoTest, CsvWriterRejectsComma) {
  const std::string path = Path("detections.csv");
  DetectionsWriter writer(path);
  Detection d;
  d.camera = "node1";
  d.name = "T1,3";
  ExpectError<FormatError>([&] { writer.Write(d); },
                           {"detections.csv: column name:", "comma"});
  d.name = "T1\n3";
  ExpectError<FormatError>([&] { writer.Write(d); },
                           {"detections.csv: column name:", "line break"});
}

TEST_F(IoTest, TruthImagePointRowTooShort) {
  const std::string path = Path("truth.json");
  TruthWriter(path, NetworkFromJson(NetworkJson(), "net.json"), {}, std::nullopt)
      .Close();
  json j = ReadJsonFile(path);
  j["image_points"] = json::parse(R"([["node1", 0, "cube/T1.1", 1022.4, 733.1]])");
  const std::string bad = WriteJson("truth.json", j);
  ExpectError<FormatError>([&] { ReadTruthFile(bad); },
                           {"truth.json: image_points[0]:", "at least 6 values"});
}

TEST_F(IoTest, TruthUnknownFormat) {
  const std::string path = Path("truth.json");
  TruthWriter(path, NetworkFromJson(NetworkJson(), "net.json"), {}, std::nullopt)
      .Close();
  json j = ReadJsonFile(path);
  j["format"] = "retrotrack.truth/0";
  WriteJson("truth.json", j);
  ExpectError<FormatError>([&] { ReadTruthFile(path); },
                           {"truth.json: format:", "retrotrack.truth/0"});
}

TEST_F(IoTest, TruthNestedNetworkError) {
  const std::string path = Path("truth.json");
  {
    TruthWriter writer(path, NetworkFromJson(NetworkJson(), "net.json"), {},
                       std::nullopt);
    writer.Close();
  }
  json j = ReadJsonFile(path);
  j["network"]["cameras"][1]["fx"] = "x";
  WriteJson("truth.json", j);
  ExpectError<FormatError>([&] { ReadTruthFile(path); },
                           {"truth.json: network: cameras[1].fx: expected a number"});
}

TEST_F(IoTest, TruthPoseOfUnknownObject) {
  const std::string path = Path("truth.json");
  {
    TruthWriter writer(path, NetworkFromJson(NetworkJson(), "net.json"), {},
                       std::nullopt);
    TruthPose pose;
    pose.T_world_object["ghost"] = Rigid3d();
    writer.AddPose(pose);
    writer.Close();
  }
  ExpectError<FormatError>([&] { ReadTruthFile(path); },
                           {"truth.json: poses[0].T_world_object.ghost:"});
}

TEST_F(IoTest, TcpReportMissingTcp) {
  json j = TcpJson();
  j.erase("tcp");
  const std::string path = WriteJson("tcp.json", j);
  ExpectError<FormatError>([&] { ReadTcpReport(path); },
                           {"tcp.json: tcp: missing key"});
}

TEST_F(IoTest, TcpReportMethodWithShortVector) {
  json j = TcpJson();
  j["groups"][0]["methods"]["contact"]["tcp"] = {1, 2};
  const std::string path = WriteJson("tcp.json", j);
  ExpectError<FormatError>([&] { ReadTcpReport(path); },
                           {"tcp.json: groups[0].methods.contact.tcp:", "3 values"});
}

TEST_F(IoTest, TcpReportUnknownFormat) {
  json j = TcpJson();
  j["format"] = "retrotrack.tcp/9";
  const std::string path = WriteJson("tcp.json", j);
  ExpectError<FormatError>([&] { ReadTcpReport(path); },
                           {"tcp.json: format:", "retrotrack.tcp/9"});
}

// ---------------------------------------------------------------- limits
// The bounds of modules/core/limits.h (docs/FORMATS.md section 12): refused
// with the file and the key or line, before the content is processed.

TEST_F(IoTest, JsonFolderAndEmptyFile) {
  fs::create_directories(Path("object.json"));
  ExpectError<IoError>([&] { ReadObjectFile(Path("object.json")); },
                       {"object.json: is a directory"});
  const std::string empty = WriteText("empty.json", " \n\t\n");
  ExpectError<FormatError>([&] { ReadObjectFile(empty); }, {"empty.json: empty file"});
}

TEST_F(IoTest, JsonFileLargerThanTheLimitIsRefusedUnread) {
  const std::string path = WriteText("huge.json", "");
  // Sparse: nothing is written, and a reader that read it would find zeros
  // (not JSON) rather than the size.
  fs::resize_file(path, static_cast<std::uintmax_t>(kMaxJsonFileBytes) + 1);
  ExpectError<FormatError>([&] { ReadJsonFile(path); },
                           {"huge.json: 268435457 bytes", "256 MiB"});
}

TEST_F(IoTest, JsonNestingLimit) {
  const std::string at_limit =
      std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  EXPECT_NO_THROW(ReadJsonFile(WriteText("ok.json", at_limit)));
  // Brackets inside strings (an escaped quote among them) are not nesting;
  // the 101st level is refused at its line and column.
  const std::string text = "{\"s\": \"\\\"" + std::string(200, '[') +
                           "\",\n \"d\": " + std::string(kMaxJsonDepth, '[') +
                           std::string(kMaxJsonDepth, ']') + "}";
  ExpectError<FormatError>([&] { ReadJsonFile(WriteText("deep.json", text)); },
                           {"deep.json: line 2, column 106:", "deeper than 100"});
  // A million deep: the dataset reader copies the document it parsed, which
  // would recurse once per level.
  fs::create_directories(Path("ds"));
  WriteText("ds/dataset.json", std::string(1000000, '[') + std::string(1000000, ']'));
  ExpectError<FormatError>([&] { ReadDataset(Path("ds")); },
                           {"dataset.json: line 1, column 101:"});
}

TEST_F(IoTest, JsonNumberBeyondADouble) {
  json j = CubeJson();
  const std::string text = std::regex_replace(
      j.dump(), std::regex("\"diameter\":6\\.0"), "\"diameter\":1e400");
  ASSERT_NE(text.find("1e400"), std::string::npos);
  ExpectError<FormatError>([&] { ReadObjectFile(WriteText("cube.json", text)); },
                           {"cube.json: not valid JSON:", "1e400"});
}

TEST(JsonIoTest, ExcerptKeepsWholeCharacters) {
  EXPECT_EQ(Excerpt("short", 64), "short");
  EXPECT_EQ(Excerpt(std::string(65, 'x'), 64), std::string(64, 'x') + "...");
  // "a" then e-acute (2 bytes): a cut after 2 bytes would split it.
  EXPECT_EQ(Excerpt("a\xC3\xA9z", 2), "a...");
  EXPECT_EQ(Excerpt("a\xC3\xA9z", 3), "a\xC3\xA9...");
  EXPECT_EQ(JsonExcerpt(json(std::string(100, 'y')), 10), "\"yyyyyyyyy...");
  const std::string key(1000, 'k');
  EXPECT_EQ(JsonPath("features", key), "features." + std::string(64, 'k') + "...");
}

TEST_F(IoTest, NameLengthLimit) {
  json j = CubeJson();
  j["name"] = std::string(kMaxNameBytes, 'n');
  EXPECT_EQ(ObjectFromJson(j, "cube.json").name.size(), kMaxNameBytes);
  j["name"] = std::string(kMaxNameBytes + 1, 'n');
  try {
    ObjectFromJson(j, "cube.json");
    ADD_FAILURE() << "a name of 256 bytes was read";
  } catch (const FormatError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("cube.json: name: name \"nnn"), std::string::npos)
        << message;
    EXPECT_NE(message.find("of 256 bytes, more than the 255"), std::string::npos);
    EXPECT_LT(message.size(), 200u);  // the name is shown by its start
  }
}

TEST_F(IoTest, NetworkImageSizeLimits) {
  json j = NetworkJson();
  // 65536 x 2048 is 2^27 pixels exactly: the largest image there may be.
  j["cameras"][0]["image_size"] = {kMaxImageSide, 2048};
  EXPECT_EQ(NetworkFromJson(j, "net.json").cameras[0].camera.width, kMaxImageSide);
  j["cameras"][0]["image_size"] = {kMaxImageSide + 1, 1};
  ExpectError<FormatError>([&] { NetworkFromJson(j, "net.json"); },
                           {"net.json: cameras[0].image_size[0]: 65537 pixels"});
  j["cameras"][0]["image_size"] = {2448, 1000000000};
  ExpectError<FormatError>([&] { NetworkFromJson(j, "net.json"); },
                           {"net.json: cameras[0].image_size[1]: 1000000000 pixels"});
  j["cameras"][0]["image_size"] = {kMaxImageSide, 2049};
  ExpectError<FormatError>(
      [&] { NetworkFromJson(j, "net.json"); },
      {"net.json: cameras[0].image_size: 65536 x 2049 pixels", "134217728"});
}

TEST_F(IoTest, NetworkCameraCount) {
  json j = NetworkJson();
  j["cameras"] = json::array();
  ExpectError<FormatError>([&] { NetworkFromJson(j, "net.json"); },
                           {"net.json: cameras: expected at least one camera"});
  const json camera = NetworkJson()["cameras"][0];
  for (int i = 0; i < kMaxCameras; ++i) {
    j["cameras"].push_back(camera);
    j["cameras"].back()["id"] = "node" + std::to_string(i);
  }
  EXPECT_EQ(NetworkFromJson(j, "net.json").cameras.size(),
            static_cast<size_t>(kMaxCameras));
  j["cameras"].push_back(camera);
  ExpectError<FormatError>([&] { NetworkFromJson(j, "net.json"); },
                           {"net.json: cameras: 1025 cameras, more than the 1024"});
}

TEST_F(IoTest, ObjectTargetAndTileCounts) {
  json j = CubeJson();
  j.erase("tiles");
  j["targets"] = json::array();
  for (int i = 0; i < kMaxTargetsPerObject; ++i) {
    j["targets"].push_back({{"name", "t" + std::to_string(i)},
                            {"xyz", {i, 0, 0}},
                            {"diameter", 6.0},
                            {"shape", "sphere"}});
  }
  EXPECT_EQ(ObjectFromJson(j, "big.json").targets.size(),
            static_cast<size_t>(kMaxTargetsPerObject));
  // The count is checked before the targets: the extra one need not even be
  // a target.
  j["targets"].push_back(0);
  ExpectError<FormatError>([&] { ObjectFromJson(j, "big.json"); },
                           {"big.json: targets: 100001 targets, more than the 100000"});
  json tiles = CubeJson();
  tiles["tiles"] = json::array();
  for (int i = 0; i <= kMaxTilesPerObject; ++i) tiles["tiles"].push_back(0);
  ExpectError<FormatError>([&] { ObjectFromJson(tiles, "tiles.json"); },
                           {"tiles.json: tiles: 100001 tiles, more than the 100000"});
}

TEST_F(IoTest, DatasetFrameAndCameraCounts) {
  json j = DatasetJson();
  j["frames"] = json::array();
  for (int i = 0; i <= kMaxFrames; ++i) j["frames"].push_back(0);
  ExpectError<FormatError>(
      [&] { DatasetFromJson(j, "dataset.json"); },
      {"dataset.json: frames: 1000001 frames, more than the 1000000"});
  json cameras = DatasetJson();
  cameras["cameras"] = json::array();
  for (int i = 0; i <= kMaxCameras; ++i) {
    cameras["cameras"].push_back("n" + std::to_string(i));
  }
  ExpectError<FormatError>([&] { DatasetFromJson(cameras, "dataset.json"); },
                           {"dataset.json: cameras: 1025 cameras, more than the 1024"});
}

TEST_F(IoTest, CsvLineAtTheLimitIsRead) {
  // kMaxLineBytes without the line break (here "\r\n") is still a line.
  const std::string path =
      WriteText("one.csv", "a\n" + std::string(kMaxLineBytes, 'x') + "\r\nb\n");
  CsvReader csv(path);
  std::vector<std::string> fields;
  ASSERT_TRUE(csv.Next(&fields));
  EXPECT_EQ(fields[0].size(), kMaxLineBytes);
  ASSERT_TRUE(csv.Next(&fields));
  EXPECT_EQ(fields[0], "b");
}

TEST_F(IoTest, CsvLongLineIsRefusedUnread) {
  // 30 MB without a line break: refused at its line after about 1 MiB.
  const std::string header = "camera,frame\n";
  const std::string path =
      WriteText("long.csv", header + "node1," + std::string(30000000, '7'));
  CsvReader csv(path);
  std::vector<std::string> fields;
  ExpectError<FormatError>(
      [&] { csv.Next(&fields); },
      {"long.csv: line 2: longer than 1048576 bytes (1 MiB): refused unread"});
  EXPECT_LT(csv.Tell(), static_cast<long long>(header.size() + kMaxLineBytes + 8192));
  // One byte over the limit, with its line break, is refused as well.
  const std::string over =
      WriteText("over.csv", header + std::string(kMaxLineBytes + 1, 'x') + "\n");
  CsvReader over_csv(over);
  ExpectError<FormatError>([&] { over_csv.Next(&fields); },
                           {"over.csv: line 2: longer than"});
  // And a header.
  const std::string long_header = WriteText("header.csv", std::string(2000000, 'h'));
  ExpectError<FormatError>([&] { CsvReader reader(long_header); },
                           {"header.csv: line 1: longer than"});
}

TEST_F(IoTest, CsvFolderJsonAndLongFields) {
  fs::create_directories(Path("log.csv"));
  ExpectError<IoError>([&] { CsvReader csv(Path("log.csv")); },
                       {"log.csv: is a directory"});
  const std::string report = WriteJson("tcp.json", TcpJson());
  ExpectError<FormatError>(
      [&] { ReadPoseLog(report); },
      {"tcp.json: line 1: starts with '{': this is a TCP report (JSON)"});
  // A field is shown by its first 64 bytes.
  const std::string path = WriteText("poses.csv", std::string(kPoseLogHeader) + "0," +
                                                      std::string(1000, 'z') +
                                                      ",cube,lost,,,,,,,,,,,0,0,,\n");
  try {
    ReadPoseLog(path);
    ADD_FAILURE() << "a time of 1000 letters was read";
  } catch (const FormatError& e) {
    const std::string message = e.what();
    EXPECT_NE(
        message.find("poses.csv: line 2: column time: expected a number, got \"zzz"),
        std::string::npos)
        << message;
    EXPECT_NE(message.find("zzz...\""), std::string::npos) << message;
    EXPECT_LT(message.size(), 200u);
  }
}

TEST_F(IoTest, NulBytesAreRefused) {
  // fgets would have dropped what follows a NUL byte and read the rest of
  // the row as if it were whole.
  const std::string csv = WriteText("nul.csv", std::string("a,b\n1,2\nx\0,y\n", 13));
  CsvReader reader(csv);
  std::vector<std::string> fields;
  ASSERT_TRUE(reader.Next(&fields));
  ExpectError<FormatError>([&] { reader.Next(&fields); },
                           {"nul.csv: line 3: holds a NUL byte"});
  const std::string header = WriteText("header.csv", std::string("a\0,b\n", 5));
  ExpectError<FormatError>([&] { CsvReader bad(header); },
                           {"header.csv: line 1: holds a NUL byte"});
  const std::string tum = WriteText("nul.tum", std::string("0 1 2 3 0 0 0 1\0\n", 17));
  ExpectError<FormatError>([&] { ReadTumFile(tum); },
                           {"nul.tum: line 1: holds a NUL byte"});
}

TEST_F(IoTest, TumReadsTheSpecsLines) {
  const std::string path = WriteText(
      "cube.tum",
      "# cube\n\n0.5 0.9 -0.1 0.5 0 0 0.7071067811865476 0.7071067811865476\n");
  const std::vector<TumPose> poses = ReadTumFile(path);
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses[0].time, 0.5);
  EXPECT_NEAR(poses[0].T_world_object.translation.x(), 900.0, 1e-9);  // m -> mm
  EXPECT_NEAR(poses[0].T_world_object.rotation.z(), 0.7071067811865476, 1e-12);
}

TEST_F(IoTest, TumMalformedLines) {
  const std::pair<std::string, std::string> cases[] = {
      {"0 1 2 3 0 0 0", "expected 8 numbers"},
      {"0 1 2 3 0 0 0 1 5", "more than 8 values"},
      {"0 nan 2 3 0 0 0 1", "expected 8 numbers"},
      {"0 1 2 3 0 0 0 1e400", "expected 8 numbers"},
      {"0 1 2 3 0 0 0 2", "quaternion is not unit"},
      {"0 1 2 3 0 0 0 1x", "more than 8 values"},
  };
  for (const auto& [line, what] : cases) {
    SCOPED_TRACE(line);
    const std::string path = WriteText("t.tum", "# c\n" + line + "\n");
    ExpectError<FormatError>([&] { ReadTumFile(path); }, {"t.tum: line 2: " + what});
  }
  const std::string long_line = WriteText("long.tum", "0 " + std::string(3000000, '1'));
  ExpectError<FormatError>([&] { ReadTumFile(long_line); },
                           {"long.tum: line 1: longer than"});
  fs::create_directories(Path("dir.tum"));
  ExpectError<IoError>([&] { ReadTumFile(Path("dir.tum")); },
                       {"dir.tum: is a directory"});
}

TEST_F(IoTest, TcpReportSigmasAndSphere) {
  json j = TcpJson();
  j["methods"]["contact_sphere"] = {
      {"tcp", {1, 2, 3}}, {"sphere", {0, 0, 95}}, {"sphere_sigma", {0.01, 0.02, 0.03}}};
  const TcpReport report = ReadTcpReport(WriteJson("tcp.json", j));
  // Kept with the method's other keys, as before.
  EXPECT_EQ(report.methods.at("contact_sphere").extra.at("sphere")[2], 95);
  const std::pair<std::string, std::string> bad[] = {
      {"/sigma/1", "bad.json: sigma[1]: a standard deviation must be >= 0"},
      {"/methods/contact/sigma/0", "bad.json: methods.contact.sigma[0]:"},
      {"/methods/contact_sphere/sphere_sigma/2",
       "bad.json: methods.contact_sphere.sphere_sigma[2]:"},
  };
  for (const auto& [pointer, what] : bad) {
    SCOPED_TRACE(pointer);
    json k = j;
    k[json::json_pointer(pointer)] = -0.001;
    ExpectError<FormatError>([&] { ReadTcpReport(WriteJson("bad.json", k)); }, {what});
  }
  json k = j;
  k["methods"]["contact_sphere"]["sphere"] = {0, 95};
  ExpectError<FormatError>([&] { ReadTcpReport(WriteJson("bad.json", k)); },
                           {"methods.contact_sphere.sphere: expected an array of 3"});
}

}  // namespace
}  // namespace retrotrack

namespace retrotrack {
namespace {

TEST_F(IoTest, DetectionsFrameReaderTakesRowsInAnyOrder) {
  // Two nodes' logs one after the other, the second out of frame order, a
  // blank line inside a run: each frame gathers its rows from every run, in
  // file order; the index keeps one entry a run.
  const std::string header = "camera,frame,u,v,name,diameter_px,peak,quality\n";
  const std::string path = WriteText("two_nodes.csv", header +
                                                          "node1,0,10,10,a,8,200,1\n"
                                                          "node1,0,11,10,b,8,200,1\n"
                                                          "node1,1,12,10,a,8,200,1\n"
                                                          "node2,1,20,10,a,8,200,1\n"
                                                          "\n"
                                                          "node2,1,21,10,b,8,200,1\n"
                                                          "node2,0,22,10,a,8,200,1\n"
                                                          "node2,2,23,10,a,8,200,1\n");
  DetectionsFrameReader reader({path}, {"node1", "node2", "node3"});
  EXPECT_EQ(reader.frames().Frames(), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(reader.unordered_files(), 1);
  EXPECT_TRUE(reader.HasFrame(2));
  EXPECT_FALSE(reader.HasFrame(3));
  std::vector<CameraDetections> images;
  reader.Read(0, &images);
  ASSERT_EQ(images.size(), 3u);
  ASSERT_EQ(images[0].blobs.size(), 2u);
  EXPECT_EQ(images[0].blobs[1].u, 11);
  ASSERT_EQ(images[1].blobs.size(), 1u);
  EXPECT_EQ(images[1].blobs[0].u, 22);
  EXPECT_EQ(images[2].status, CameraDetections::Status::kMissing);
  reader.Read(1, &images);
  ASSERT_EQ(images[1].blobs.size(), 2u);
  EXPECT_EQ(images[1].blobs[1].u, 21);
  EXPECT_EQ(images[0].blobs.size(), 1u);
  reader.Read(3, &images);
  EXPECT_EQ(images[0].status, CameraDetections::Status::kMissing);
}

}  // namespace
}  // namespace retrotrack

namespace retrotrack {
namespace {

TEST(Provenance, EveryJsonOutputSaysHowItWasMade) {
  // SHA-256 test vector (FIPS 180-2, "abc").
  EXPECT_EQ(Sha256Hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const fs::path dir = fs::temp_directory_path() / "retrotrack_provenance_test";
  fs::create_directories(dir);
  const std::string input = (dir / "in.json").string();
  const std::string text = "{\"format\": \"retrotrack.object/1\", \"x\": 1}\n";
  std::ofstream(input) << text;
  char arg0[] = "/usr/bin/retrotrack", arg1[] = "tcp", arg2[] = "--out";
  char* argv[] = {arg0, arg1, arg2};
  SetProgram("9.9.9", 3, argv);
  ReadJsonFile(input);
  AddProvenanceNote("noise", {{"sigma_mm", 0.01}});
  const std::string output = (dir / "out.json").string();
  WriteJsonFile(output, json{{"format", "retrotrack.tcp/1"}});
  const json p = ReadJsonFile(output).at("provenance");
  EXPECT_EQ(p.at("version"), "9.9.9");
  EXPECT_EQ(p.at("command"), json({"retrotrack", "tcp", "--out"}));
  EXPECT_EQ(p.at("noise").at("sigma_mm"), 0.01);
  EXPECT_TRUE(std::regex_match(p.at("time").get<std::string>(),
                               std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)")));
  bool found = false;
  for (const json& in : p.at("inputs")) {
    if (in.at("path") != input) continue;
    found = true;
    EXPECT_EQ(in.at("bytes"), text.size());
    EXPECT_EQ(in.at("sha256"), Sha256Hex(text));
  }
  EXPECT_TRUE(found) << p.dump();
  // A document without a format (not one of the spec's) is written as given.
  WriteJsonFile(output, json{{"x", 1}});
  EXPECT_FALSE(ReadJsonFile(output).contains("provenance"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace retrotrack

namespace retrotrack {
namespace {

// The frames of a dataset as DatasetFrameReader streams them.
std::vector<FrameInfo> StreamedFrames(const std::string& path) {
  DatasetFrameReader reader(path);
  std::vector<FrameInfo> frames;
  FrameInfo f;
  while (reader.Next(&f)) frames.push_back(f);
  return frames;
}

TEST_F(IoTest, DatasetFramesStreamAsReadDatasetReadsThem) {
  // "frames" between other keys, a string holding brackets, quotes and an
  // escaped "frames", nested objects before it, odd white space, tags in a
  // non-alphabetical order: the stream gives what ReadDataset gives.
  const std::string text =
      "{ \"format\" : \"retrotrack.dataset/1\",\n"
      "  \"note\": {\"a\": [1, {\"b\": \"]}\\\"frames\\\"[{\"}], \"c\": -1.5e-3},\n"
      "  \"cameras\":[\"node1\",\"node2\"],\"frames\":\t[\n"
      "   {\"frame\":0,\"time\":0.0,\"tags\":{\"z\":1,\"a\":\"x]\"}} ,\r\n"
      "   {\"time\": 0.5, \"frame\": 3},{\"frame\":7,\"time\":1e1}\n"
      "  ],\n"
      "  \"images\": \"{camera}/{frame:06d}.png\" }\n";
  const std::string path = WriteText("dataset.json", text);
  const Dataset whole = ReadDataset(path);
  std::vector<int> seen;
  const Dataset header =
      ReadDatasetHeader(path, [&](const FrameInfo& f) { seen.push_back(f.frame); });
  EXPECT_TRUE(header.frames.empty());
  EXPECT_EQ(header.file, path);
  EXPECT_EQ(header.cameras, whole.cameras);
  EXPECT_EQ(seen, (std::vector<int>{0, 3, 7}));
  const std::vector<FrameInfo> streamed = StreamedFrames(path);
  ASSERT_EQ(streamed.size(), whole.frames.size());
  for (size_t i = 0; i < streamed.size(); ++i) {
    EXPECT_EQ(streamed[i].frame, whole.frames[i].frame);
    EXPECT_EQ(streamed[i].time, whole.frames[i].time);
    EXPECT_EQ(streamed[i].tags, whole.frames[i].tags);
  }
  EXPECT_EQ(TagsToString(streamed[0].tags), "z=1;a=x]");

  // No frames, and an empty list.
  EXPECT_TRUE(
      StreamedFrames(
          WriteText("none.json",
                    "{\"format\":\"retrotrack.dataset/1\",\"cameras\":[\"a\"]}"))
          .empty());
  EXPECT_TRUE(
      StreamedFrames(WriteText("empty.json",
                               "{\"format\":\"retrotrack.dataset/1\",\"frames\":[ "
                               "],\"cameras\":[\"a\"]}"))
          .empty());
  // Given twice, refused by the header (a reader would keep either).
  const std::string twice =
      WriteText("twice.json",
                "{\"format\":\"retrotrack.dataset/"
                "1\",\"cameras\":[\"a\"],\"frames\":[{\"frame\":0,"
                "\"time\":0}],\"frames\":[{\"frame\":1,\"time\":0}]}");
  EXPECT_THROW(
      {
        try {
          ReadDatasetHeader(twice, nullptr);
        } catch (const FormatError& e) {
          EXPECT_NE(std::string(e.what()).find("frames: given twice"),
                    std::string::npos)
              << e.what();
          throw;
        }
      },
      FormatError);
  // A file cut short since its header was read: IoError, not a crash.
  DatasetFrameReader reader(
      WriteText("cut.json", text.substr(0, text.find("{\"time\""))));
  FrameInfo f;
  EXPECT_THROW(
      {
        while (reader.Next(&f)) {
        }
      },
      IoError);
}

TEST_F(IoTest, FrameSetKeepsRanges) {
  FrameSet set;
  for (int f = 0; f < 100000; ++f) set.Add(f);
  for (int f = 200000; f < 200010; f += 2) set.Add(f);
  EXPECT_EQ(set.ranges().size(), 6u);
  EXPECT_EQ(set.size(), 100005);
  EXPECT_TRUE(set.Contains(99999));
  EXPECT_FALSE(set.Contains(100000));
  EXPECT_TRUE(set.Contains(200008));
  EXPECT_FALSE(set.Contains(200009));
  EXPECT_EQ(set.CountIn(99990, 200004), 10 + 3);
  // Out of order and repeated, merged into the same ranges.
  FrameSet shuffled;
  for (int f : {5, 3, 4, 9, 3, 0, 1, 2, 7, std::numeric_limits<int>::max()})
    shuffled.Add(f);
  EXPECT_EQ(shuffled.ranges(),
            (std::vector<std::pair<int, int>>{
                {0, 5},
                {7, 7},
                {9, 9},
                {std::numeric_limits<int>::max(), std::numeric_limits<int>::max()}}));
  FrameSet other;
  other.AddRange(0, 4);
  other.AddRange(9, 20);
  EXPECT_EQ(shuffled.FirstNotIn(other, 10),
            (std::vector<int>{5, 7, std::numeric_limits<int>::max()}));
  EXPECT_EQ(shuffled.FirstNotIn(other, 1), (std::vector<int>{5}));
  EXPECT_TRUE(other.FirstNotIn(other, 10).empty());
}

TEST_F(IoTest, DetectionsFrameReaderStreamsALogInFrameOrder) {
  // 300 frames, 2 rows each but none for frames 100-149 (the node dropped
  // out) and the log ends at 299: in order, backwards, repeated and missing
  // frames all give the rows of the file, from checkpoints every 64 runs.
  std::string text = "camera,frame,u,v,name,diameter_px,peak,quality\n";
  for (int f = 0; f < 300; ++f) {
    if (f >= 100 && f < 150) continue;
    for (int k = 0; k < 2; ++k) {
      text += "node1," + std::to_string(f) + "," + std::to_string(f) + "." +
              std::to_string(k) + ",1,a,8,200,1\n";
    }
  }
  const std::string path = WriteText("node1.csv", text);
  DetectionsFrameReader reader({path}, {"node1"});
  EXPECT_EQ(reader.unordered_files(), 0);
  EXPECT_EQ(reader.frames().ranges(),
            (std::vector<std::pair<int, int>>{{0, 99}, {150, 299}}));
  std::vector<CameraDetections> images;
  const auto check = [&](int f) {
    reader.Read(f, &images);
    ASSERT_EQ(images.size(), 1u);
    if (f < 0 || (f >= 100 && f < 150) || f >= 300) {
      EXPECT_EQ(images[0].status, CameraDetections::Status::kMissing) << f;
      return;
    }
    ASSERT_EQ(images[0].blobs.size(), 2u) << f;
    EXPECT_DOUBLE_EQ(images[0].blobs[1].u, f + 0.1) << f;
    EXPECT_EQ(images[0].blobs[0].frame, f);
  };
  for (int f = 0; f < 320; ++f) check(f);
  for (int f = 319; f >= 0; f -= 7) check(f);
  for (int f : {5, 5, 299, 0, 64, 63, 65, 128, 160, 299, 301}) check(f);
}

}  // namespace
}  // namespace retrotrack
