// Monte Carlo of the TCP methods on simulated probing (the paper's protocol,
// modules/sim): the TCP error of every method against the tracking noise,
// the cone of contact directions and the number of frames, one factor at a
// time from the issue's baseline (0.01 mm / 0.004 deg per axis, 1% of tool
// poses off by 1.5 mm, tilt 15..40 deg, 5 frames per direction, 2 positions
// x 3 repeats x 8 directions). Prints a Markdown table of the RMS error
// |TCP - truth| over the trials, per method.
//
//   retrotrack bench tcp [--trials 200] [--calib DIR]
#include "bench/tcp_bench.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "modules/core/errors.h"
#include "modules/core/object.h"
#include "modules/sim/probing.h"
#include "modules/tcp/tcp_from_pose_log.h"

namespace retrotrack {

namespace {

struct Scenario {
  std::string factor;  // what varies
  std::string value;
  TcpMotionOptions motion;
  TrackingNoiseOptions noise;
};

struct Outcome {
  std::map<std::string, double> sum_sq;  // per method
  std::map<std::string, int> count;
  double sum_cone_deg = 0.0;
  double sum_sigma = 0.0;
  int unreliable = 0;
  int failed = 0;
  int trials = 0;
  int frames = 0;
};

std::vector<Scenario> Scenarios() {
  std::vector<Scenario> list;
  const Scenario base{"baseline", "", TcpMotionOptions(), IssueTrackingNoise()};
  for (double sigma : {0.0025, 0.005, 0.01, 0.02, 0.05}) {
    Scenario s = base;
    s.factor = "noise mm / deg";
    s.noise.sigma_mm = sigma;
    s.noise.sigma_deg = 0.004 * sigma / 0.01;
    char text[64];
    std::snprintf(text, sizeof(text), "%.4g / %.4g", sigma, s.noise.sigma_deg);
    s.value = text;
    list.push_back(s);
  }
  for (auto [lo, hi] : std::vector<std::pair<double, double>>{
           {2, 5}, {5, 10}, {10, 20}, {15, 40}, {30, 50}}) {
    Scenario s = base;
    s.factor = "tilt deg";
    s.motion.min_tilt_deg = lo;
    s.motion.max_tilt_deg = hi;
    s.value = std::to_string(static_cast<int>(lo)) + ".." +
              std::to_string(static_cast<int>(hi));
    list.push_back(s);
  }
  for (double fraction : {0.0, 0.01, 0.05}) {
    Scenario s = base;
    s.factor = "outliers (1.5 mm)";
    s.noise.outlier_fraction = fraction;
    s.value = std::to_string(static_cast<int>(std::lround(100 * fraction))) + "%";
    list.push_back(s);
  }
  for (int k : {1, 2, 5, 15, 45}) {
    Scenario s = base;
    s.factor = "frames/direction";
    s.motion.frames_per_direction = k;
    s.value = std::to_string(k);
    list.push_back(s);
  }
  return list;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

// One trial of a scenario into the outcome: simulate, calibrate, accumulate.
void RunTrial(const Scenario& s, int t, const ObjectModel& cube,
              const ObjectModel& artefact, const Eigen::Vector3d& truth, Outcome* out) {
  TcpMotionOptions motion = s.motion;
  motion.seed = 1000 + t;
  TrackingNoiseOptions noise = s.noise;
  noise.seed = 5000 + t;
  const std::vector<PoseRecord> log = SimulateProbingLog(cube, artefact, motion, noise);
  TcpPoseLogInput input;
  input.source = "simulated probing";
  input.tool = artefact.name;
  input.reference = cube.name;
  input.sphere_centre_reference = cube.FindFeature("sphere")->xyz;
  TcpOptions options;
  options.radius_mm = *cube.FindFeature("sphere")->radius_mm;
  options.bootstrap_samples = 0;
  ++out->trials;
  try {
    const TcpCalibration c = CalibrateTcpFromPoseLog(log, input, options);
    out->frames = static_cast<int>(log.size() / 2);
    for (const std::string& m : TcpMethodNames()) {
      const auto it = c.methods.find(m);
      if (it == c.methods.end()) continue;
      out->sum_sq[m] += (it->second.tcp_mm - truth).squaredNorm();
      out->count[m] += 1;
    }
    out->sum_cone_deg += c.methods.at("contact").coverage->cone_half_angle_deg;
    out->sum_sigma += c.sigma_mm ? c.sigma_mm->norm() : 0.0;
    out->unreliable += c.reliable ? 0 : 1;
  } catch (const InputError&) {
    ++out->failed;
  }
}

void PrintRow(const Scenario& s, Outcome& out) {
  const int ok = out.trials - out.failed;
  std::printf("| %s | %s | %d | %.1f |", s.factor.c_str(), s.value.c_str(), out.frames,
              ok > 0 ? out.sum_cone_deg / ok : 0.0);
  for (const std::string& m : TcpMethodNames()) {
    if (out.count[m] == 0) {
      std::printf(" - |");
    } else {
      std::printf(" %.4f |", std::sqrt(out.sum_sq[m] / out.count[m]));
    }
  }
  std::printf(
      " %.4f | %d/%d%s |\n", ok > 0 ? out.sum_sigma / ok : 0.0, out.unreliable,
      out.trials,
      out.failed > 0 ? (" (" + std::to_string(out.failed) + " failed)").c_str() : "");
  std::fflush(stdout);
}

}  // namespace

void AddTcpBenchFlags(CLI::App* app, TcpBenchOptions* options) {
  app->add_option("--trials", options->trials, "trials per scenario")
      ->capture_default_str();
  app->add_option("--calib", options->calib_dir,
                  "folder with cube.json and artefact.json (default: the source tree's "
                  "calib/)");
}

int RunTcpBench(const TcpBenchOptions& options) {
  const std::string calib = options.calib_dir.empty()
                                ? std::string(RETROTRACK_SOURCE_DIR) + "/calib"
                                : options.calib_dir;
  const ObjectModel cube = ReadObjectFile(calib + "/cube.json");
  const ObjectModel artefact = ReadObjectFile(calib + "/artefact.json");
  const Eigen::Vector3d truth = artefact.FindFeature("tcp")->xyz;
  const auto start = std::chrono::steady_clock::now();
  std::printf(
      "| factor | value | frames | cone deg | contact | lsq | paper1 | paper2 | "
      "paper2_z3 | contact sigma | unreliable |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Scenario& s : Scenarios()) {
    Outcome out;
    for (int t = 0; t < options.trials; ++t)
      RunTrial(s, t, cube, artefact, truth, &out);
    PrintRow(s, out);
  }
  std::printf(
      "\nRMS of |TCP - truth| in mm over %d trials per row; cone: contact cone "
      "half-angle in the tool frame; contact sigma: |1-sigma| reported; "
      "%.1f s.\n",
      options.trials, SecondsSince(start));
  return 0;
}

}  // namespace retrotrack
