// The COLMAP export (modules/bundle/export.h) of an adjusted network: the
// simulated cell with exact projections of the cube in a few frames, some
// observations rejected and one moved by a pixel. Parsed back, the model
// holds the network to 1e-9, every kept observation once, the points of two
// views or more where the cameras see them; read by COLMAP itself (when
// installed), the counts agree, as text and converted to binary, and COLMAP's
// bundle adjuster measures the reprojection error we do.
#include "modules/bundle/export.h"

#include <filesystem>
#include <map>
#include <random>
#include <tuple>

#include <gtest/gtest.h>

#include "modules/core/errors.h"
#include "modules/core/object.h"
#include "modules/pose/predict.h"
#include "modules/sim/cell.h"
#include "tests/bundle/colmap_model.h"

namespace retrotrack {
namespace {

using namespace testing_colmap;

std::string Dir(const std::string& name) {
  const std::string dir = std::string(RETROTRACK_BINARY_DIR) + "/export_test/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(std::filesystem::path(dir).parent_path());
  return dir;
}

// The cell's network (one camera rational), the cube at random poses, its
// exact projections; every 37th observation rejected, observation 10 moved
// by 1 px in u.
struct Model {
  Network network;
  std::vector<Rigid3d> T_world_frames;
  std::vector<NetworkProblem::Observation> observations;
  static constexpr int kMoved = 10;

  explicit Model(int frames) {
    CellOptions cell;
    cell.seed = 3;
    network = MakeCell(cell);
    // Camera 2 (index 1) rational (OpenCV's 8 terms, FULL_OPENCV's k4 k5 k6).
    Camera& rational = network.cameras[1].camera;
    rational.num_distortion = 8;
    rational.distortion[5] = 0.02;
    rational.distortion[6] = -0.01;
    rational.distortion[7] = 0.005;
    const ObjectModel cube = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> uni(-1, 1);
    std::normal_distribution<double> g(0, 1);
    std::vector<TargetImage> predicted;
    for (int f = 0; f < frames; ++f) {
      T_world_frames.emplace_back(
          Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized(),
          Eigen::Vector3d(900 + 400 * uni(rng), 400 * uni(rng), 600 + 250 * uni(rng)));
      for (size_t c = 0; c < network.cameras.size(); ++c) {
        const NetworkCamera& node = network.cameras[c];
        const Rigid3d T_camera_object = node.T_camera_world * T_world_frames[f];
        PredictTargetImages(cube, node.camera, T_camera_object, PredictOptions(),
                            &predicted);
        for (size_t t = 0; t < cube.targets.size(); ++t) {
          Eigen::Vector2d uv;
          if (predicted[t].state != TargetImage::kSought ||
              !node.camera.Project(T_camera_object * cube.targets[t].xyz, &uv)) {
            continue;
          }
          observations.push_back({static_cast<int>(c), f, cube.targets[t].xyz, uv, 0.02,
                                  observations.size() % 37 == 36});
        }
      }
    }
    observations[kMoved].uv_px.x() += 1.0;
  }

  // Per (frame, target), how many kept observations it has.
  std::map<std::tuple<int, double, double, double>, int> KeptViews() const {
    std::map<std::tuple<int, double, double, double>, int> views;
    for (const NetworkProblem::Observation& o : observations) {
      if (!o.rejected)
        ++views[{o.frame, o.xyz_object.x(), o.xyz_object.y(), o.xyz_object.z()}];
    }
    return views;
  }
  // The points of two views or more, and their views (COLMAP's observations).
  void Expected(int* kept, int* points, int* tracked) const {
    *kept = *points = *tracked = 0;
    for (const auto& [key, n] : KeptViews()) {
      *kept += n;
      *points += n >= 2;
      *tracked += n >= 2 ? n : 0;
    }
  }
};

TEST(ColmapExport, TheCamerasReadBackAsTheNetworks) {
  const Model model(4);
  const std::string dir = Dir("cameras");
  const ColmapExport e =
      WriteColmapModel(dir, model.network, model.T_world_frames, model.observations);
  EXPECT_TRUE(e.warnings.empty());
  const std::map<int, ColmapCamera> cameras = ReadColmapCameras(dir + "/cameras.txt");
  ASSERT_EQ(cameras.size(), model.network.cameras.size());
  EXPECT_EQ(e.cameras, static_cast<int>(cameras.size()));
  for (size_t c = 0; c < model.network.cameras.size(); ++c) {
    const Camera& cam = model.network.cameras[c].camera;
    ASSERT_EQ(cameras.count(c + 1), 1u);
    const ColmapCamera& k = cameras.at(c + 1);
    EXPECT_EQ(k.model, "FULL_OPENCV");
    EXPECT_EQ(k.width, cam.width);
    EXPECT_EQ(k.height, cam.height);
    ASSERT_EQ(k.params.size(), 12u);
    EXPECT_NEAR(k.params[0], cam.fx, 1e-9);
    EXPECT_NEAR(k.params[1], cam.fy, 1e-9);
    // COLMAP's pixel (0, 0) is the top-left pixel's corner, ours its centre.
    EXPECT_NEAR(k.params[2] - 0.5, cam.cx, 1e-9);
    EXPECT_NEAR(k.params[3] - 0.5, cam.cy, 1e-9);
    for (int i = 0; i < 8; ++i) {
      const double expected = i < cam.num_distortion ? cam.distortion[i] : 0.0;
      EXPECT_NEAR(k.params[4 + i], expected, 1e-12) << "camera " << c << ", term " << i;
    }
  }
}

TEST(ColmapExport, ImagesAndPointsHoldEveryKeptObservationOnce) {
  const Model model(4);
  const std::string dir = Dir("model");
  const ColmapExport e =
      WriteColmapModel(dir, model.network, model.T_world_frames, model.observations);
  int kept = 0, expected_points = 0, tracked = 0;
  model.Expected(&kept, &expected_points, &tracked);
  ASSERT_LT(tracked, kept);  // some targets seen by one camera only
  EXPECT_EQ(e.keypoints, kept);
  EXPECT_EQ(e.observations, tracked);
  EXPECT_EQ(e.points, expected_points);
  const std::map<int, ColmapImage> images = ReadColmapImages(dir + "/images.txt");
  const std::map<long, ColmapPoint3D> points = ReadColmapPoints(dir + "/points3D.txt");
  ASSERT_EQ(images.size(), model.network.cameras.size());
  ASSERT_EQ(static_cast<int>(points.size()), expected_points);
  const NetworkProblem::Observation& moved = model.observations[Model::kMoved];
  const auto views_by_target = model.KeptViews();
  int keypoints = 0, linked = 0, moved_seen = 0;
  long moved_point = -1;
  for (const auto& [id, image] : images) {
    const NetworkCamera& node = model.network.cameras[id - 1];
    EXPECT_EQ(image.name, node.camera.id);
    EXPECT_EQ(image.camera, id);
    EXPECT_LT(
        (image.q_camera_world.toRotationMatrix() - node.T_camera_world.RotationMatrix())
            .norm(),
        1e-12);
    EXPECT_LT((image.t_camera_world - node.T_camera_world.translation).norm(), 1e-9);
    for (size_t k = 0; k < image.xy.size(); ++k, ++keypoints) {
      // In our pixels, the keypoint is one of the camera's kept observations.
      const Eigen::Vector2d ours = image.xy[k] - Eigen::Vector2d(0.5, 0.5);
      const NetworkProblem::Observation* o = nullptr;
      for (const NetworkProblem::Observation& c : model.observations) {
        if (c.camera == id - 1 && !c.rejected && (c.uv_px - ours).norm() < 1e-9) o = &c;
      }
      ASSERT_NE(o, nullptr) << image.name << " keypoint " << k;
      const int views = views_by_target.at(
          {o->frame, o->xyz_object.x(), o->xyz_object.y(), o->xyz_object.z()});
      if (image.point3d[k] == -1) {
        EXPECT_EQ(views, 1) << image.name << " keypoint " << k;
        continue;
      }
      ++linked;
      ASSERT_EQ(points.count(image.point3d[k]), 1u) << image.name << " keypoint " << k;
      const ColmapPoint3D& point = points.at(image.point3d[k]);
      EXPECT_EQ(static_cast<int>(point.track.size()), views);
      // The point is where the camera sees it, at the keypoint.
      Eigen::Vector2d uv;
      ASSERT_TRUE(node.camera.Project(node.T_camera_world * point.xyz, &uv));
      const bool is_moved = o == &moved;
      moved_seen += is_moved;
      if (is_moved) moved_point = image.point3d[k];
      EXPECT_NEAR((uv - ours).norm(), is_moved ? 1.0 : 0.0, 1e-6)
          << image.name << " " << k;
      // Its track names this keypoint.
      bool listed = false;
      for (const auto& [i, j] : point.track)
        listed |= i == id && j == static_cast<int>(k);
      EXPECT_TRUE(listed) << image.name << " keypoint " << k;
    }
  }
  EXPECT_EQ(keypoints, kept);
  EXPECT_EQ(linked, tracked);
  EXPECT_EQ(moved_seen, 1) << "the moved observation's target is seen by one camera";
  // A point's error: its track's mean reprojection error, 1 px on one camera
  // of the moved one's.
  for (const auto& [id, point] : points) {
    EXPECT_NEAR(point.error, id == moved_point ? 1.0 / point.track.size() : 0.0, 1e-6)
        << "point " << id;
  }
}

TEST(ColmapExport, ColmapReadsTheModelAsTextAndAsBinary) {
  if (!ColmapInstalled()) {
    GTEST_SKIP() << "colmap is not installed (Debian package colmap; "
                    "scripts/install-deps installs it)";
  }
  const Model model(6);
  const std::string dir = Dir("colmap");
  const ColmapExport e =
      WriteColmapModel(dir, model.network, model.T_world_frames, model.observations);
  double error_sum = 0;
  for (const auto& [id, point] : ReadColmapPoints(dir + "/points3D.txt"))
    error_sum += point.error;
  const ColmapAnalysis text = AnalyzeColmapModel(dir);
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_EQ(text.cameras, e.cameras) << text.output;
  EXPECT_EQ(text.images, e.images) << text.output;
  EXPECT_EQ(text.registered, e.images) << text.output;
  EXPECT_EQ(text.points, e.points) << text.output;
  EXPECT_EQ(text.observations, e.observations) << text.output;
  EXPECT_NEAR(text.mean_error_px, error_sum / e.points, 1e-6) << text.output;
  // COLMAP projects the points through the cameras as we do: its camera
  // model, pose and pixel conventions are ours (a half-pixel slip or a
  // distortion term out of place would cost tenths of a pixel; the one
  // observation moved by 1 px costs a little).
  std::string output;
  const double ours = OurInitialCostPx(dir, model.network);
  EXPECT_GT(ours, 1e-3);
  EXPECT_NEAR(ColmapInitialCostPx(dir, dir + "/adjusted", &output), ours, 1e-5)
      << output;
  ASSERT_EQ(ConvertColmapModelToBinary(dir, dir + "/bin", &output), 0) << output;
  for (const char* f : {"cameras.bin", "images.bin", "points3D.bin"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/bin/" + f)) << f;
  const ColmapAnalysis binary = AnalyzeColmapModel(dir + "/bin");
  ASSERT_EQ(binary.exit_code, 0) << binary.output;
  EXPECT_EQ(binary.points, e.points);
  EXPECT_EQ(binary.observations, e.observations);
}

TEST(ColmapExport, ABadFolderOrCameraIdOrIndexIsNamed) {
  const Model model(1);
  const std::string missing = Dir("no_parent") + "/model";
  try {
    WriteColmapModel(missing, model.network, model.T_world_frames, model.observations);
    ADD_FAILURE() << "no error for " << missing;
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  Network spaced = model.network;
  spaced.cameras[1].camera.id = "node 2";
  try {
    WriteColmapModel(Dir("spaced"), spaced, model.T_world_frames, model.observations);
    ADD_FAILURE() << "no error for a camera id with a space";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("node 2"), std::string::npos) << e.what();
  }
  std::vector<NetworkProblem::Observation> bad = model.observations;
  bad[3].frame = 1;  // there is one frame
  EXPECT_THROW(WriteColmapModel(Dir("bad"), model.network, model.T_world_frames, bad),
               InputError);
}

TEST(ColmapExport, TermsBeyondFullOpenCvAreLeftOutAndTheCameraNamed) {
  Model model(1);
  Camera& prism = model.network.cameras[2].camera;
  prism.num_distortion = 12;
  prism.distortion[8] = 1e-3;  // s1
  const std::string dir = Dir("prism");
  const ColmapExport e =
      WriteColmapModel(dir, model.network, model.T_world_frames, model.observations);
  ASSERT_EQ(e.warnings.size(), 1u);
  EXPECT_NE(e.warnings[0].find(prism.id), std::string::npos) << e.warnings[0];
  const std::map<int, ColmapCamera> cameras = ReadColmapCameras(dir + "/cameras.txt");
  ASSERT_EQ(cameras.at(3).params.size(), 12u);
  for (int i = 0; i < 8; ++i)
    EXPECT_NEAR(cameras.at(3).params[4 + i], prism.distortion[i], 1e-12) << i;
  // Thin-prism terms all zero: nothing is lost, nothing said.
  prism.distortion[8] = 0;
  EXPECT_TRUE(WriteColmapModel(Dir("prism0"), model.network, model.T_world_frames,
                               model.observations)
                  .warnings.empty());
}

}  // namespace
}  // namespace retrotrack
