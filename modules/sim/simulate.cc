#include "modules/sim/simulate.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/network.h"
#include "modules/core/pose_log.h"
#include "modules/core/truth.h"
#include "modules/image/image.h"
#include "modules/sim/default_objects.h"

namespace retrotrack {

namespace fs = std::filesystem;

void SimulateOptions::Check() const {
  if (scenario != "tcp" && scenario != "calibration") {
    throw UsageError("--scenario: expected tcp or calibration, got '" + scenario + "'");
  }
  if (image_extension != "png" && image_extension != "tif") {
    throw UsageError("--image-format: expected png or tif");
  }
  if (cameras < 1 || cameras > 64) throw UsageError("--cameras: expected 1 to 64");
  if (frames_per_direction < 1)
    throw UsageError("--frames-per-direction: must be >= 1");
  if (positions < 1 || positions > 8) throw UsageError("--positions: expected 1 to 8");
  if (repeats < 1) throw UsageError("--repeats: must be >= 1");
  if (frames < 1) throw UsageError("--frames: must be >= 1");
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

SimulateSummary Simulate(const std::string& out_dir, const SimulateOptions& options,
                         const ProgressFn& progress) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();

  CellOptions cell;
  cell.num_cameras = options.cameras;
  cell.seed = options.seed;
  const Network network = MakeCell(cell);

  std::vector<ObjectModel> models;
  models.push_back(options.cube_file.empty() ? DefaultCube()
                                             : ReadObjectFile(options.cube_file));
  std::vector<SimFrame> frames;
  std::optional<TruthTcp> tcp;
  if (options.scenario == "tcp") {
    models.push_back(options.artefact_file.empty()
                         ? DefaultArtefact()
                         : ReadObjectFile(options.artefact_file));
    TcpMotionOptions motion;
    motion.frames_per_direction = options.frames_per_direction;
    motion.positions = options.positions;
    motion.repeats = options.repeats;
    motion.seed = options.seed;
    frames = MakeTcpMotion(models[0], models[1], motion);
    const Feature* f = models[1].FindFeature("tcp");
    tcp = TruthTcp{models[1].name, f->xyz};
  } else {
    CalibrationMotionOptions motion;
    motion.frames = options.frames;
    motion.seed = options.seed;
    frames = MakeCalibrationMotion(models[0], motion);
  }

  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw IoError(out_dir + ": cannot create folder: " + ec.message());
  Dataset dataset;
  dataset.root = out_dir;
  dataset.images = "{camera}/{frame:06d}." + options.image_extension;
  for (const NetworkCamera& c : network.cameras) {
    dataset.cameras.push_back(c.camera.id);
    fs::create_directories(fs::path(out_dir) / c.camera.id, ec);
    if (ec) throw IoError(out_dir + "/" + c.camera.id + ": cannot create folder");
  }
  for (const SimFrame& f : frames) dataset.frames.push_back(f.info);
  WriteDatasetFile((fs::path(out_dir) / "dataset.json").string(), dataset);
  WriteNetworkFile((fs::path(out_dir) / "network_truth.json").string(), network);

  std::map<std::string, ObjectModel> object_map;
  for (const ObjectModel& m : models) object_map[m.name] = m;
  TruthWriter truth((fs::path(out_dir) / "truth.json").string(), network, object_map,
                    tcp);
  PoseLogWriter true_poses((fs::path(out_dir) / "poses_truth.csv").string());

  const int n_cameras = static_cast<int>(network.cameras.size());
  int n_threads = options.threads > 0
                      ? options.threads
                      : static_cast<int>(std::thread::hardware_concurrency());
  n_threads = std::clamp(n_threads, 1, n_cameras);

  RenderOptions render = options.render;
  render.bits = options.bits;
  struct Worker {
    explicit Worker(const RenderOptions& o) : renderer(o) {}
    ImageRenderer renderer;
    Image image;
    double render_seconds = 0;
  };
  std::vector<std::unique_ptr<Worker>> workers;
  for (int t = 0; t < n_threads; ++t)
    workers.push_back(std::make_unique<Worker>(render));

  SimulateSummary summary;
  std::vector<std::vector<TruthImagePoint>> points(n_cameras), faint(n_cameras);
  std::vector<std::string> errors(n_threads);
  for (size_t fi = 0; fi < frames.size(); ++fi) {
    const SimFrame& frame = frames[fi];
    std::vector<SceneObject> scene;
    for (const ObjectModel& m : models) {
      auto it = frame.T_world_object.find(m.name);
      if (it != frame.T_world_object.end()) scene.push_back({&m, it->second});
    }
    auto work = [&](int t) {
      try {
        for (int c = t; c < n_cameras; c += n_threads) {
          Worker& w = *workers[t];
          points[c].clear();
          const auto t0 = std::chrono::steady_clock::now();
          // One seed per image, independent of the thread that renders it.
          const uint64_t seed =
              options.seed * 1000003ull + frame.info.frame * 131ull + c;
          w.renderer.Render(network.cameras[c].camera,
                            network.cameras[c].T_camera_world, scene, frame.info.frame,
                            seed, &w.image, &points[c]);
          faint[c] = w.renderer.faint();
          w.render_seconds +=
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                  .count();
          WriteImage(dataset.ImagePath(network.cameras[c].camera.id, frame.info.frame),
                     w.image);
        }
      } catch (const std::exception& e) {
        errors[t] = e.what();
      }
    };
    std::vector<std::thread> threads;
    for (int t = 1; t < n_threads; ++t) threads.emplace_back(work, t);
    work(0);
    for (auto& th : threads) th.join();
    for (const std::string& e : errors) {
      if (!e.empty()) throw IoError(e);
    }
    TruthPose pose;
    pose.frame = frame.info.frame;
    pose.T_world_object = frame.T_world_object;
    truth.AddPose(pose);
    std::map<std::string, std::pair<int, int>> seen;  // object: targets, cameras
    for (int c = 0; c < n_cameras; ++c) {
      truth.AddImagePoints(points[c]);
      truth.AddFaintImagePoints(faint[c]);
      summary.image_points += static_cast<long long>(points[c].size());
      std::map<std::string, int> in_camera;
      for (const TruthImagePoint& p : points[c])
        ++in_camera[p.target.substr(0, p.target.find('/'))];
      for (const auto& [name, n] : in_camera) {
        seen[name].first += n;
        seen[name].second += 1;
      }
    }
    // The true poses as a pose log (spec section 7), to test the stages after
    // tracking on their own.
    for (const auto& [name, T_world_object] : frame.T_world_object) {
      PoseRecord r;
      r.frame = frame.info.frame;
      r.time = frame.info.time;
      r.object = name;
      r.T_world_object = T_world_object;
      r.targets = seen[name].first;
      r.cameras = seen[name].second;
      r.tags = frame.info.tags;
      true_poses.Write(r);
    }
    summary.images += n_cameras;
    summary.frames += 1;
    if (progress) {
      progress(summary.frames, static_cast<int>(frames.size()),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
                   .count());
    }
  }
  truth.Close();
  true_poses.Close();
  for (const auto& w : workers) summary.render_seconds += w->render_seconds;
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace retrotrack
