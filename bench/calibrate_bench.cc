#include "bench/calibrate_bench.h"

#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "bench/work_dir.h"
#include "modules/bundle/adjust.h"
#include "modules/bundle/calibrate_sequence.h"
#include "modules/bundle/compare.h"
#include "modules/core/check.h"
#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/thread_pool.h"
#include "modules/pipeline/frame_pipeline.h"
#include "modules/pose/predict.h"
#include "modules/sim/cell.h"
#include "modules/sim/motion.h"
#include "modules/sim/simulate.h"

namespace retrotrack {

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// The process's CPU time (all threads), s: less sensitive than wall time
// to other processes sharing the cores.
double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double Ratio(double a, double b) {
  return b > 0 ? a / b : std::numeric_limits<double>::quiet_NaN();
}

// The simulated cell's working volume (modules/sim/cell.h), as `retrotrack
// calibrate --compare` measures it.
const Eigen::Vector3d kVolumeCentre(900, 0, 600);
const Eigen::Vector3d kVolumeHalf(600, 600, 350);

class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet) {}
  void Update(const char* stage, int done, int total) const {
    if (quiet_) return;
    std::fprintf(stderr, "\rbench calibrate: %s %d/%d   ", stage, done, total);
    if (done >= total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }
  void Say(const std::string& message) const {
    if (!quiet_) std::fprintf(stderr, "bench calibrate: %s\n", message.c_str());
  }

 private:
  bool quiet_;
};

// Section 1's figures.
struct WholeResults {
  int frames = 0, cameras = 0;
  long long images = 0, blobs = 0, named = 0;            // of the detect pass
  double simulate_s = 0, detect_s = 0, calibrate_s = 0;  // wall
  double detect_cpu_s = 0, calibrate_cpu_s = 0;
  CalibrationRun run;
  NetworkComparison comparison;
};

// The detect pass: the frame pipeline with the cube, no network, its rows
// made as `retrotrack detect` makes them (not written).
void TimeDetect(const Dataset& dataset, const std::vector<ObjectModel>& objects,
                const std::vector<std::string>& sources, const Progress& progress,
                WholeResults* r) {
  FramePipeline pipeline(dataset, objects, sources, nullptr, PipelineOptions());
  std::vector<CameraDetections> rows;
  const Clock::time_point start = Clock::now();
  const double cpu_start = CpuSeconds();
  pipeline.Run(
      [&](const FrameResult& frame) {
        ToDetections(frame, dataset.cameras, &rows);
        for (size_t c = 0; c < frame.images.size(); ++c) {
          if (frame.images[c].status != CameraImage::Status::kOk) continue;
          ++r->images;
          for (const Detection& d : rows[c].blobs) {
            ++r->blobs;
            r->named += !d.name.empty();
          }
        }
      },
      [&](int done, int total) { progress.Update("detect", done, total); });
  r->detect_s = Seconds(start, Clock::now());
  r->detect_cpu_s = CpuSeconds() - cpu_start;
}

WholeResults RunWholeCalibration(const CalibrateBenchOptions& options,
                                 const WorkDir& work, const Progress& progress) {
  WholeResults r;
  r.frames = options.frames;
  r.cameras = options.cameras;
  const std::string sim = (work.path() / "calibration").string();
  SimulateOptions simulate;
  simulate.scenario = "calibration";
  simulate.frames = options.frames;
  simulate.cameras = options.cameras;
  simulate.seed = options.seed;
  const Clock::time_point start = Clock::now();
  Simulate(sim, simulate, [&](int done, int total, double) {
    progress.Update("simulate", done, total);
  });
  r.simulate_s = Seconds(start, Clock::now());
  const Dataset dataset = ReadDataset(sim);
  const std::vector<ObjectModel> objects = {DefaultCube()};
  const std::vector<std::string> sources = {"calib/cube.json"};
  TimeDetect(dataset, objects, sources, progress, &r);
  CalibrateSequence calibration(dataset, objects, sources, CalibrateSequenceOptions());
  const Clock::time_point calibrate_start = Clock::now();
  const double cpu_start = CpuSeconds();
  r.run = calibration.Run(
      [&](int done, int total) { progress.Update("calibrate", done, total); },
      [&](const std::string& message) { progress.Say(message); });
  r.calibrate_s = Seconds(calibrate_start, Clock::now());
  r.calibrate_cpu_s = CpuSeconds() - cpu_start;
  const Network truth = ReadNetworkFile(sim + "/network_truth.json");
  r.comparison =
      CompareNetworks(truth, r.run.result.network, kVolumeCentre, kVolumeHalf);
  return r;
}

void PrintWhole(const WholeResults& r) {
  const AdjustSummary& s = r.run.result.summary;
  std::printf(
      "\n1. the whole calibration: %d frames x %d cameras (the calibration scenario, "
      "5 MP PNGs), %d threads (issue 13: calibrate <= 2x detect)\n",
      r.frames, r.cameras, GlobalThreadPool().num_threads());
  std::printf("  simulate (render, write)      %8.2f s wall\n", r.simulate_s);
  std::printf(
      "  detect (read, detect, name)   %8.2f s wall, %8.2f s CPU  %lld images, %.1f "
      "blobs and %.1f named per image\n",
      r.detect_s, r.detect_cpu_s, r.images, Ratio(r.blobs, r.images),
      Ratio(r.named, r.images));
  std::printf(
      "  calibrate (CalibrateSequence) %8.2f s wall, %8.2f s CPU  %d adjustment(s), "
      "%d observations (%d rejected), rms %.4f px\n",
      r.calibrate_s, r.calibrate_cpu_s, r.run.rounds, s.observations, s.rejected,
      s.rms_px);
  std::printf(
      "  calibrate / detect            %8.2fx wall, %7.2fx CPU; beyond the detect "
      "pass (network, renaming, adjusting): %.2f s CPU\n",
      Ratio(r.calibrate_s, r.detect_s), Ratio(r.calibrate_cpu_s, r.detect_cpu_s),
      r.calibrate_cpu_s - r.detect_cpu_s);
  std::printf(
      "  against the truth: %d points over the volume, %.4f mm RMS after a rigid "
      "alignment, scale %+.1f ppm, distances %.4f mm RMS\n",
      r.comparison.points, r.comparison.rms_mm, r.comparison.scale_ppm,
      r.comparison.distance_rms_mm);
}

nlohmann::json ComparisonJson(const NetworkComparison& c) {
  return {{"points", c.points},
          {"rms_mm", c.rms_mm},
          {"scale_ppm", c.scale_ppm},
          {"distance_rms_mm", c.distance_rms_mm}};
}

nlohmann::json WholeJson(const WholeResults& r) {
  const AdjustSummary& s = r.run.result.summary;
  return {{"frames", r.frames},
          {"cameras", r.cameras},
          {"threads", GlobalThreadPool().num_threads()},
          {"images", r.images},
          {"simulate_s", r.simulate_s},
          {"detect_s", r.detect_s},
          {"calibrate_s", r.calibrate_s},
          {"detect_cpu_s", r.detect_cpu_s},
          {"calibrate_cpu_s", r.calibrate_cpu_s},
          {"calibrate_over_detect", Ratio(r.calibrate_s, r.detect_s)},
          {"calibrate_over_detect_cpu", Ratio(r.calibrate_cpu_s, r.detect_cpu_s)},
          {"adjustments", r.run.rounds},
          {"observations", s.observations},
          {"rejected", s.rejected},
          {"rms_px", s.rms_px},
          {"against_truth", ComparisonJson(r.comparison)}};
}

Rigid3d Jitter(std::mt19937_64* rng, double deg, double mm) {
  std::normal_distribution<double> g(0, 1);
  const Eigen::Vector3d w(g(*rng), g(*rng), g(*rng)), t(g(*rng), g(*rng), g(*rng));
  return Rigid3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, w.normalized())),
      mm * t.normalized());
}

// The cell's true projections of the cube along the calibration motion: the
// targets PredictTargetImages expects to be seen, with noise.
NetworkProblem TrueProjections(const Network& truth, const ObjectModel& cube,
                               int frames, const CalibrateBenchOptions& options) {
  CalibrationMotionOptions motion;
  motion.frames = frames;
  motion.seed = options.seed;
  const std::vector<SimFrame> sim = MakeCalibrationMotion(cube, motion);
  NetworkProblem problem;
  for (const NetworkCamera& c : truth.cameras)
    problem.cameras.push_back({c.camera, c.T_camera_world});
  std::mt19937_64 rng(options.seed + frames);
  std::normal_distribution<double> noise(0, options.noise_px);
  std::vector<TargetImage> predicted;
  for (const SimFrame& s : sim) {
    const auto it = s.T_world_object.find(cube.name);
    if (it == s.T_world_object.end()) continue;
    const int f = static_cast<int>(problem.frames.size());
    problem.frames.push_back({s.info.frame, it->second});
    for (size_t c = 0; c < truth.cameras.size(); ++c) {
      const NetworkCamera& node = truth.cameras[c];
      const Rigid3d T_camera_object = node.T_camera_world * it->second;
      PredictTargetImages(cube, node.camera, T_camera_object, PredictOptions(),
                          &predicted);
      for (size_t t = 0; t < cube.targets.size(); ++t) {
        Eigen::Vector2d uv;
        if (predicted[t].state != TargetImage::kSought ||
            !node.camera.Project(T_camera_object * cube.targets[t].xyz, &uv)) {
          continue;
        }
        uv += Eigen::Vector2d(noise(rng), noise(rng));
        problem.observations.push_back(
            {static_cast<int>(c), f, cube.targets[t].xyz, uv, options.noise_px, false});
      }
    }
  }
  return problem;
}

// The start: every camera's intrinsics off, every camera but the world's
// (the first) and every frame's cube moved.
void PerturbStart(uint64_t seed, NetworkProblem* problem) {
  std::mt19937_64 rng(seed);
  for (size_t c = 0; c < problem->cameras.size(); ++c) {
    Camera& cam = problem->cameras[c].camera;
    cam.fx *= 1.01;
    cam.fy *= 0.99;
    cam.cx += 10;
    cam.cy -= 10;
    cam.distortion[0] += 0.01;
    cam.distortion[1] -= 0.02;
    cam.distortion[2] += 2e-4;
    if (c > 0) {
      problem->cameras[c].T_camera_world =
          Jitter(&rng, 0.5, 5) * problem->cameras[c].T_camera_world;
    }
  }
  for (NetworkProblem::Frame& f : problem->frames)
    f.T_world_object = Jitter(&rng, 0.3, 3) * f.T_world_object;
}

// A row of section 2.
struct AdjustRow {
  int frames = 0;
  AdjustSummary summary;
  double seconds = 0;
  NetworkComparison comparison;
};

AdjustRow TimeAdjustment(const CalibrateBenchOptions& options, const Network& truth,
                         const ObjectModel& cube, int frames) {
  AdjustRow row;
  row.frames = frames;
  NetworkProblem problem = TrueProjections(truth, cube, frames, options);
  PerturbStart(options.seed + 1000 + frames, &problem);
  const Clock::time_point start = Clock::now();
  AdjustNetwork(AdjustOptions(), &problem, &row.summary);
  row.seconds = Seconds(start, Clock::now());
  Network adjusted = truth;
  for (size_t c = 0; c < adjusted.cameras.size(); ++c) {
    adjusted.cameras[c].camera = problem.cameras[c].camera;
    adjusted.cameras[c].T_camera_world = problem.cameras[c].T_camera_world;
  }
  row.comparison = CompareNetworks(truth, adjusted, kVolumeCentre, kVolumeHalf);
  return row;
}

std::vector<AdjustRow> RunAdjustments(const CalibrateBenchOptions& options,
                                      const Progress& progress) {
  CellOptions cell;
  cell.num_cameras = options.cameras;
  cell.seed = options.seed;
  const Network truth = MakeCell(cell);
  const ObjectModel cube = DefaultCube();
  std::vector<AdjustRow> rows;
  for (size_t i = 0; i < options.adjust_frames.size(); ++i) {
    progress.Update("adjust", static_cast<int>(i), options.adjust_frames.size());
    rows.push_back(TimeAdjustment(options, truth, cube, options.adjust_frames[i]));
  }
  progress.Update("adjust", rows.size(), rows.size());
  return rows;
}

void PrintAdjustments(const CalibrateBenchOptions& options,
                      const std::vector<AdjustRow>& rows) {
  std::printf(
      "\n2. the adjustment alone (AdjustNetwork, %d cameras, %d threads): true "
      "projections along the calibration motion, %.3f px noise, a perturbed start\n",
      options.cameras, GlobalThreadPool().num_threads(), options.noise_px);
  std::printf(
      "  frames  observations  rounds  iterations  seconds   rms px   truth: mm RMS  "
      "ppm    distances mm\n");
  for (const AdjustRow& r : rows) {
    std::printf("  %6d  %12d  %6d  %10d  %7.3f  %7.4f  %13.5f  %+5.1f  %12.5f%s\n",
                r.frames, r.summary.observations, r.summary.rounds,
                r.summary.iterations, r.seconds, r.summary.rms_px, r.comparison.rms_mm,
                r.comparison.scale_ppm, r.comparison.distance_rms_mm,
                r.summary.converged ? "" : "  (not converged)");
  }
}

nlohmann::json AdjustmentsJson(const std::vector<AdjustRow>& rows) {
  nlohmann::json j = nlohmann::json::array();
  for (const AdjustRow& r : rows) {
    j.push_back({{"frames", r.frames},
                 {"observations", r.summary.observations},
                 {"rejected", r.summary.rejected},
                 {"rounds", r.summary.rounds},
                 {"iterations", r.summary.iterations},
                 {"converged", r.summary.converged},
                 {"seconds", r.seconds},
                 {"rms_px", r.summary.rms_px},
                 {"against_truth", ComparisonJson(r.comparison)}});
  }
  return j;
}

}  // namespace

void CalibrateBenchOptions::Check() const {
  CHECK_OPTION("CalibrateBenchOptions", frames, frames > 0);
  CHECK_OPTION("CalibrateBenchOptions", cameras, cameras >= 2 && cameras <= 64);
  CHECK_OPTION("CalibrateBenchOptions", noise_px, noise_px > 0);
  for (int n : adjust_frames) {
    if (n <= 0) {
      throw OptionError("CalibrateBenchOptions.adjust_frames: " + std::to_string(n) +
                        " frames (must be > 0)");
    }
  }
}

int RunCalibrateBench(const CalibrateBenchOptions& options) {
  options.Check();
  const Clock::time_point start = Clock::now();
  const Progress progress(options.quiet);
  nlohmann::json j = {{"cameras", options.cameras},
                      {"seed", options.seed},
                      {"threads", GlobalThreadPool().num_threads()}};
  if (options.whole) {
    const WorkDir work(options.work_dir, "retrotrack_bench_calibrate");
    const WholeResults whole = RunWholeCalibration(options, work, progress);
    PrintWhole(whole);
    j["whole"] = WholeJson(whole);
  }
  const std::vector<AdjustRow> rows = RunAdjustments(options, progress);
  PrintAdjustments(options, rows);
  j["adjust"] = AdjustmentsJson(rows);
  const double seconds = Seconds(start, Clock::now());
  std::printf("\nbench calibrate: %.1f s\n", seconds);
  j["seconds"] = seconds;
  if (options.json) std::printf("%s\n", j.dump().c_str());
  return 0;
}

}  // namespace retrotrack
