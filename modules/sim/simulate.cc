#include "modules/sim/simulate.h"

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "modules/core/check.h"
#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/interrupt.h"
#include "modules/core/network.h"
#include "modules/core/pose_log.h"
#include "modules/core/thread_pool.h"
#include "modules/core/truth.h"
#include "modules/image/image.h"
#include "modules/sim/default_objects.h"

namespace retrotrack {

namespace fs = std::filesystem;

void SimulateOptions::Check() const {
  CHECK_OPTION("SimulateOptions", scenario,
               scenario == "tcp" || scenario == "calibration");
  CHECK_OPTION("SimulateOptions", image_extension,
               image_extension == "png" || image_extension == "tif");
  CHECK_OPTION("SimulateOptions", cameras, cameras >= 1 && cameras <= 64);
  CHECK_OPTION("SimulateOptions", frames_per_direction, frames_per_direction >= 1);
  CHECK_OPTION("SimulateOptions", positions, positions >= 1 && positions <= 8);
  CHECK_OPTION("SimulateOptions", repeats, repeats >= 1);
  CHECK_OPTION("SimulateOptions", frames, frames >= 1);
  CHECK_OPTION("SimulateOptions", bits, bits == 8 || bits == 16);
  RenderOptions r = render;
  r.bits = bits;
  r.Check();
}

ObjectModel DefaultCube() {
  return ObjectFromJson(nlohmann::json::parse(kDefaultCubeJson), "calib/cube.json");
}

ObjectModel DefaultArtefact() {
  return ObjectFromJson(nlohmann::json::parse(kDefaultArtefactJson),
                        "calib/artefact.json");
}

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// What is simulated: the objects and their motion.
struct Scenario {
  std::vector<ObjectModel> models;  // the cube first, then the tool (tcp)
  std::vector<SimFrame> frames;
  std::optional<TruthTcp> tcp;
};

Scenario MakeScenario(const SimulateOptions& options) {
  Scenario s;
  s.models.push_back(options.cube_file.empty() ? DefaultCube()
                                               : ReadObjectFile(options.cube_file));
  if (options.scenario == "tcp") {
    s.models.push_back(options.artefact_file.empty()
                           ? DefaultArtefact()
                           : ReadObjectFile(options.artefact_file));
    TcpMotionOptions motion;
    motion.frames_per_direction = options.frames_per_direction;
    motion.positions = options.positions;
    motion.repeats = options.repeats;
    motion.seed = options.seed;
    s.frames = MakeTcpMotion(s.models[0], s.models[1], motion);
    const Feature* f = s.models[1].FindFeature("tcp");
    s.tcp = TruthTcp{s.models[1].name, f->xyz};
  } else {
    CalibrationMotionOptions motion;
    motion.frames = options.frames;
    motion.seed = options.seed;
    s.frames = MakeCalibrationMotion(s.models[0], motion);
  }
  return s;
}

// The dataset's folders, dataset.json and network_truth.json.
Dataset WriteDatasetFiles(const std::string& out_dir, const Network& network,
                          const std::vector<SimFrame>& frames,
                          const std::string& image_extension) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw IoError(out_dir + ": cannot create folder: " + ec.message());
  Dataset dataset;
  dataset.root = out_dir;
  dataset.images = "{camera}/{frame:06d}." + image_extension;
  for (const NetworkCamera& c : network.cameras) {
    dataset.cameras.push_back(c.camera.id);
    fs::create_directories(fs::path(out_dir) / c.camera.id, ec);
    if (ec) throw IoError(out_dir + "/" + c.camera.id + ": cannot create folder");
  }
  for (const SimFrame& f : frames) dataset.frames.push_back(f.info);
  WriteDatasetFile((fs::path(out_dir) / "dataset.json").string(), dataset);
  WriteNetworkFile((fs::path(out_dir) / "network_truth.json").string(), network);
  return dataset;
}

// A thread's renderer and image, one per slot of the pool, made on the
// slot's first use.
struct RenderSlot {
  explicit RenderSlot(const RenderOptions& o) : renderer(o) {}
  ImageRenderer renderer;
  Image image;
  double render_seconds = 0;
};

// Renders and writes every camera's image of one frame on the thread pool;
// points[c] and faint[c] receive camera c's truth rows.
void RenderFrame(const Network& network, const Dataset& dataset, const SimFrame& frame,
                 const std::vector<SceneObject>& scene, const RenderOptions& render,
                 uint64_t seed, std::vector<std::unique_ptr<RenderSlot>>* slots,
                 std::vector<std::vector<TruthImagePoint>>* points,
                 std::vector<std::vector<TruthImagePoint>>* faint) {
  const int n_cameras = static_cast<int>(network.cameras.size());
  GlobalThreadPool().ParallelFor(n_cameras, [&](int c, int slot) {
    std::unique_ptr<RenderSlot>& w = (*slots)[slot];
    if (!w) w = std::make_unique<RenderSlot>(render);
    (*points)[c].clear();
    const auto t0 = std::chrono::steady_clock::now();
    // One seed per image, independent of the thread that renders it.
    const uint64_t image_seed = seed * 1000003ull + frame.info.frame * 131ull + c;
    w->renderer.Render(network.cameras[c].camera, network.cameras[c].T_camera_world,
                       scene, frame.info.frame, image_seed, &w->image, &(*points)[c]);
    (*faint)[c] = w->renderer.faint();
    w->render_seconds += SecondsSince(t0);
    WriteImage(dataset.ImagePath(network.cameras[c].camera.id, frame.info.frame),
               w->image);
  });
}

// The frame's truth rows, and the true poses as a pose log (spec section 7,
// to test the stages after tracking on their own) with the number of
// targets and cameras that see each object. Returns the target images.
long long WriteFrameTruth(const SimFrame& frame,
                          const std::vector<std::vector<TruthImagePoint>>& points,
                          const std::vector<std::vector<TruthImagePoint>>& faint,
                          TruthWriter* truth, PoseLogWriter* true_poses) {
  TruthPose pose;
  pose.frame = frame.info.frame;
  pose.T_world_object = frame.T_world_object;
  truth->AddPose(pose);
  long long image_points = 0;
  std::map<std::string, std::pair<int, int>> seen;  // object: targets, cameras
  for (size_t c = 0; c < points.size(); ++c) {
    truth->AddImagePoints(points[c]);
    truth->AddFaintImagePoints(faint[c]);
    image_points += static_cast<long long>(points[c].size());
    std::map<std::string, int> in_camera;
    for (const TruthImagePoint& p : points[c])
      ++in_camera[p.target.substr(0, p.target.find('/'))];
    for (const auto& [name, n] : in_camera) {
      seen[name].first += n;
      seen[name].second += 1;
    }
  }
  for (const auto& [name, T_world_object] : frame.T_world_object) {
    PoseRecord r;
    r.frame = frame.info.frame;
    r.time = frame.info.time;
    r.object = name;
    r.T_world_object = T_world_object;
    r.targets = seen[name].first;
    r.cameras = seen[name].second;
    r.tags = frame.info.tags;
    true_poses->Write(r);
  }
  return image_points;
}

}  // namespace

SimulateSummary Simulate(const std::string& out_dir, const SimulateOptions& options,
                         const ProgressFn& progress) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();

  CellOptions cell;
  cell.num_cameras = options.cameras;
  cell.seed = options.seed;
  const Network network = options.network_file.empty()
                              ? MakeCell(cell)
                              : ReadNetworkFile(options.network_file);
  const Scenario scenario = MakeScenario(options);
  const Dataset dataset =
      WriteDatasetFiles(out_dir, network, scenario.frames, options.image_extension);
  std::map<std::string, ObjectModel> object_map;
  for (const ObjectModel& m : scenario.models) object_map[m.name] = m;
  TruthWriter truth((fs::path(out_dir) / "truth.json").string(), network, object_map,
                    scenario.tcp);
  PoseLogWriter true_poses((fs::path(out_dir) / "poses_truth.csv").string());

  RenderOptions render = options.render;
  render.bits = options.bits;
  std::vector<std::unique_ptr<RenderSlot>> slots(GlobalThreadPool().num_threads());
  const size_t n_cameras = network.cameras.size();
  std::vector<std::vector<TruthImagePoint>> points(n_cameras), faint(n_cameras);
  std::vector<SceneObject> scene;
  SimulateSummary summary;
  for (const SimFrame& frame : scenario.frames) {
    ThrowIfInterrupted();
    scene.clear();
    for (const ObjectModel& m : scenario.models) {
      auto it = frame.T_world_object.find(m.name);
      if (it != frame.T_world_object.end()) scene.push_back({&m, it->second});
    }
    RenderFrame(network, dataset, frame, scene, render, options.seed, &slots, &points,
                &faint);
    summary.image_points += WriteFrameTruth(frame, points, faint, &truth, &true_poses);
    summary.images += static_cast<int>(n_cameras);
    summary.frames += 1;
    if (progress) {
      progress(summary.frames, static_cast<int>(scenario.frames.size()),
               SecondsSince(start));
    }
  }
  truth.Close();
  true_poses.Close();
  for (const auto& w : slots) {
    if (w) summary.render_seconds += w->render_seconds;
  }
  summary.seconds = SecondsSince(start);
  return summary;
}

}  // namespace retrotrack
