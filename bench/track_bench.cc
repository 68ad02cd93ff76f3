#include "bench/track_bench.h"

#include "bench/codes_bench.h"
#include "bench/work_dir.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "modules/core/check.h"
#include "modules/core/dataset.h"
#include "modules/core/detections.h"
#include "modules/core/errors.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/thread_pool.h"
#include "modules/detect/detect.h"
#include "modules/naming/identify.h"
#include "modules/pipeline/frame_pipeline.h"
#include "modules/sim/cell.h"
#include "modules/sim/render.h"
#include "modules/sim/simulate.h"
#include "modules/track/frame_tracker.h"
#include "modules/track/track_sequence.h"

namespace retrotrack {

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

double Ratio(double a, double b) {
  return b > 0 ? a / b : std::numeric_limits<double>::quiet_NaN();
}

// The resident set of this process now (kB, /proc/self/status VmRSS).
long CurrentRssKb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return 0;
}

// A child process's outcome.
struct ChildRun {
  int exit_code = -1;  // -1: killed by a signal
  long max_rss_kb = 0;
  double wall_s = 0, cpu_s = 0;
};

// Runs commands as child processes and reports their peak memory. A child's
// ru_maxrss is at least its parent's resident set at fork (Linux carries the
// old address space's high-water mark across exec; with posix_spawn's
// CLONE_VM, the parent's own high-water mark), so the children are not
// forked from the bench, which holds rendered images, but from a launcher
// forked before the bench allocates anything: the floor is then the size of
// the bare executable.
class ChildLauncher {
 public:
  // Forks the launcher: call while the process is small and has one thread.
  ChildLauncher() {
    int request[2], reply[2];
    if (pipe(request) != 0 || pipe(reply) != 0) {
      throw IoError(std::string("bench track: pipe: ") + std::strerror(errno));
    }
    rss_at_fork_kb_ = CurrentRssKb();
    std::fflush(nullptr);
    pid_ = fork();
    if (pid_ < 0)
      throw IoError(std::string("bench track: fork: ") + std::strerror(errno));
    if (pid_ == 0) {
      close(request[1]);
      close(reply[0]);
      Serve(request[0], reply[1]);
      _exit(0);
    }
    close(request[0]);
    close(reply[1]);
    to_launcher_ = request[1];
    from_launcher_ = reply[0];
  }
  ~ChildLauncher() {
    close(to_launcher_);  // the launcher exits at end of file
    close(from_launcher_);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
  ChildLauncher(const ChildLauncher&) = delete;
  ChildLauncher& operator=(const ChildLauncher&) = delete;

  long rss_at_fork_kb() const { return rss_at_fork_kb_; }

  // argv[0] is the executable; stdout and stderr go to output_path.
  ChildRun Run(const std::vector<std::string>& argv, const std::string& output_path) {
    std::string message;
    for (const std::string& a : argv) message += a + '\0';
    message += output_path + '\0';
    const uint64_t size = message.size();
    if (!WriteAll(to_launcher_, &size, sizeof(size)) ||
        !WriteAll(to_launcher_, message.data(), message.size())) {
      throw IoError("bench track: the child launcher is gone");
    }
    ChildRun run;
    if (!ReadAll(from_launcher_, &run, sizeof(run))) {
      throw IoError("bench track: the child launcher is gone");
    }
    return run;
  }

 private:
  static bool WriteAll(int fd, const void* data, size_t n) {
    const char* p = static_cast<const char*>(data);
    while (n > 0) {
      const ssize_t k = write(fd, p, n);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) return false;
      p += k;
      n -= static_cast<size_t>(k);
    }
    return true;
  }
  static bool ReadAll(int fd, void* data, size_t n) {
    char* p = static_cast<char*>(data);
    while (n > 0) {
      const ssize_t k = read(fd, p, n);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) return false;
      p += k;
      n -= static_cast<size_t>(k);
    }
    return true;
  }

  // The launcher's loop: one request (NUL-separated argv, then the output
  // path) at a time, until the bench closes the pipe.
  static void Serve(int in, int out) {
    for (;;) {
      uint64_t size = 0;
      if (!ReadAll(in, &size, sizeof(size))) return;
      std::string message(size, '\0');
      if (!ReadAll(in, message.data(), size)) return;
      std::vector<std::string> parts;
      for (size_t begin = 0; begin < message.size();) {
        const size_t end = message.find('\0', begin);
        parts.push_back(message.substr(begin, end - begin));
        begin = end + 1;
      }
      const std::string output = parts.back();
      parts.pop_back();
      std::vector<char*> argv;
      for (std::string& p : parts) argv.push_back(p.data());
      argv.push_back(nullptr);
      ChildRun run;
      const Clock::time_point start = Clock::now();
      const pid_t child = fork();
      if (child == 0) {
        const int fd = open(output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
          dup2(fd, 1);
          dup2(fd, 2);
          close(fd);
        }
        close(in);
        close(out);
        execv(argv[0], argv.data());
        _exit(127);
      }
      if (child > 0) {
        int status = 0;
        struct rusage usage;
        std::memset(&usage, 0, sizeof(usage));
        while (wait4(child, &status, 0, &usage) < 0 && errno == EINTR) {
        }
        run.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
        run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        run.max_rss_kb = usage.ru_maxrss;  // kB on Linux
        run.cpu_s = usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
                    1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
      }
      if (!WriteAll(out, &run, sizeof(run))) return;
    }
  }

  pid_t pid_ = -1;
  int to_launcher_ = -1, from_launcher_ = -1;
  long rss_at_fork_kb_ = 0;
};

// The last non-empty line of a file (a child's summary).
std::string LastLine(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty() && line.find_first_not_of(" \r") != std::string::npos)
      last = line;
  }
  // Progress lines end in '\r' rewrites; keep the text after the last one.
  const size_t cr = last.rfind('\r');
  return cr == std::string::npos ? last : last.substr(cr + 1);
}

// A rendered, detected and named frame set with its truth.
struct FrameSet {
  std::vector<Rigid3d> T_world_object;   // truth, in the objects' order
  std::vector<CameraDetections> images;  // as a detections log holds them
};

// The simple joint fit: unweighted least squares over all cameras on the
// names as given, every fit a pose (no rejection, no names across cameras).
TrackOptions SimpleJointFitOptions() {
  TrackOptions o;
  o.refine.loss = PoseLoss::kLeastSquares;
  o.sigma_floor_px = 1e3;  // every centre the same weight
  o.reject_sigmas = 1e12;
  o.max_rms_px = 1e12;
  o.predict_in_all_cameras = false;
  return o;
}

// OpenCV's single best camera: cv::solvePnP (SOLVEPNP_ITERATIVE, with the
// camera's distortion) on the camera with the most names of the object
// (names two blobs of an image carry left out, as the tracker does).
bool SingleCameraPnP(const ObjectModel& object,
                     const std::vector<NetworkCamera>& cameras,
                     const std::vector<CameraDetections>& images,
                     Rigid3d* T_world_object) {
  int best = -1;
  std::vector<cv::Point3d> best_xyz;
  std::vector<cv::Point2d> best_uv;
  std::vector<int> count(object.targets.size());
  for (size_t c = 0; c < images.size(); ++c) {
    if (images[c].status != CameraDetections::Status::kOk) continue;
    const std::vector<Detection>& blobs = images[c].blobs;
    std::vector<int> target_of(blobs.size(), -1);
    std::fill(count.begin(), count.end(), 0);
    const std::string prefix = object.name + "/";
    for (size_t i = 0; i < blobs.size(); ++i) {
      if (blobs[i].name.rfind(prefix, 0) != 0) continue;
      target_of[i] = object.FindTarget(blobs[i].name.substr(prefix.size()));
      if (target_of[i] >= 0) ++count[target_of[i]];
    }
    std::vector<cv::Point3d> xyz;
    std::vector<cv::Point2d> uv;
    for (size_t i = 0; i < blobs.size(); ++i) {
      const int t = target_of[i];
      if (t < 0 || count[t] != 1) continue;
      const Eigen::Vector3d& p = object.targets[t].xyz;
      xyz.emplace_back(p.x(), p.y(), p.z());
      uv.emplace_back(blobs[i].u, blobs[i].v);
    }
    if (xyz.size() > best_xyz.size()) {
      best = static_cast<int>(c);
      best_xyz = std::move(xyz);
      best_uv = std::move(uv);
    }
  }
  if (best < 0 || best_xyz.size() < 4) return false;
  const Camera& cam = cameras[best].camera;
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  const std::vector<double> dist(cam.distortion.begin(),
                                 cam.distortion.begin() + cam.num_distortion);
  cv::Mat rvec, tvec;
  bool solved = false;
  try {
    solved = cv::solvePnP(best_xyz, best_uv, K, dist, rvec, tvec, false,
                          cv::SOLVEPNP_ITERATIVE);
  } catch (const cv::Exception&) {
    solved = false;  // too few points for its initialisation, or degenerate
  }
  if (!solved) return false;
  cv::Matx33d Rcv;
  cv::Rodrigues(rvec, Rcv);
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = Rcv(i, j);
  }
  const Rigid3d T_camera_object = Rigid3d::FromRotationTranslation(
      R, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  if (!T_camera_object.translation.allFinite()) return false;
  *T_world_object = cameras[best].T_camera_world.Inverse() * T_camera_object;
  return true;
}

enum Method { kOurs, kCeres, kSimple, kOpenCv, kNumMethods };
const char* const kMethodNames[kNumMethods] = {
    "retrotrack FrameTracker", "FrameTracker, fits by Ceres",
    "simple joint fit (unweighted LS)", "OpenCV solvePnP best camera"};
const char* const kMethodKeys[kNumMethods] = {"retrotrack", "retrotrack_ceres",
                                              "simple_joint_fit", "opencv_best_camera"};

struct PoseOutcome {
  bool ok = false;
  double t_err_mm = 0, r_err_deg = 0;
  double sigma_t_mm = 0, sigma_r_deg = 0;  // ours only
};

// RMS errors over the poses every method gave.
struct ErrorStats {
  int common = 0;
  int posed[kNumMethods] = {};
  double t_rms[kNumMethods] = {}, r_rms[kNumMethods] = {}, t_max[kNumMethods] = {};
  double sigma_t_rms = 0, sigma_r_rms = 0;  // ours
};

// outcomes[method][i]; only entries with select(i) counted.
template <typename Select>
ErrorStats Errors(const std::vector<PoseOutcome> (&outcomes)[kNumMethods],
                  const Select& select) {
  ErrorStats s;
  const size_t n = outcomes[0].size();
  double t2[kNumMethods] = {}, r2[kNumMethods] = {};
  double st2 = 0, sr2 = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!select(i)) continue;
    bool all = true;
    for (int m = 0; m < kNumMethods; ++m) {
      s.posed[m] += outcomes[m][i].ok;
      all = all && outcomes[m][i].ok;
    }
    if (!all) continue;
    ++s.common;
    for (int m = 0; m < kNumMethods; ++m) {
      const PoseOutcome& p = outcomes[m][i];
      t2[m] += p.t_err_mm * p.t_err_mm;
      r2[m] += p.r_err_deg * p.r_err_deg;
      s.t_max[m] = std::max(s.t_max[m], p.t_err_mm);
    }
    st2 += outcomes[kOurs][i].sigma_t_mm * outcomes[kOurs][i].sigma_t_mm;
    sr2 += outcomes[kOurs][i].sigma_r_deg * outcomes[kOurs][i].sigma_r_deg;
  }
  if (s.common > 0) {
    for (int m = 0; m < kNumMethods; ++m) {
      s.t_rms[m] = std::sqrt(t2[m] / s.common);
      s.r_rms[m] = std::sqrt(r2[m] / s.common);
    }
    s.sigma_t_rms = std::sqrt(st2 / s.common);
    s.sigma_r_rms = std::sqrt(sr2 / s.common);
  }
  return s;
}

void PrintErrors(const char* label, const ErrorStats& s, int total) {
  std::printf("  %s: %d poses given by all three (of %d)\n", label, s.common, total);
  std::printf("    %-34s %6s %12s %12s %12s %10s %10s\n", "method", "posed", "t rms mm",
              "r rms deg", "t max mm", "t / ours", "r / ours");
  for (int m = 0; m < kNumMethods; ++m) {
    std::printf("    %-34s %6d %12.4f %12.5f %12.4f %10.2f %10.2f\n", kMethodNames[m],
                s.posed[m], s.t_rms[m], s.r_rms[m], s.t_max[m],
                Ratio(s.t_rms[m], s.t_rms[kOurs]), Ratio(s.r_rms[m], s.r_rms[kOurs]));
  }
  std::printf(
      "    retrotrack error / its sigma: translation %.4f / %.4f mm = %.2f, rotation "
      "%.5f / %.5f deg = %.2f\n",
      s.t_rms[kOurs], s.sigma_t_rms, Ratio(s.t_rms[kOurs], s.sigma_t_rms),
      s.r_rms[kOurs], s.sigma_r_rms, Ratio(s.r_rms[kOurs], s.sigma_r_rms));
}

nlohmann::json ErrorsJson(const ErrorStats& s) {
  nlohmann::json j;
  j["common_poses"] = s.common;
  for (int m = 0; m < kNumMethods; ++m) {
    j[kMethodKeys[m]] = {{"posed", s.posed[m]},
                         {"t_rms_mm", s.t_rms[m]},
                         {"r_rms_deg", s.r_rms[m]},
                         {"t_max_mm", s.t_max[m]},
                         {"t_over_ours", Ratio(s.t_rms[m], s.t_rms[kOurs])},
                         {"r_over_ours", Ratio(s.r_rms[m], s.r_rms[kOurs])}};
  }
  j["retrotrack"]["sigma_t_rms_mm"] = s.sigma_t_rms;
  j["retrotrack"]["sigma_r_rms_deg"] = s.sigma_r_rms;
  j["retrotrack"]["t_error_over_sigma"] = Ratio(s.t_rms[kOurs], s.sigma_t_rms);
  j["retrotrack"]["r_error_over_sigma"] = Ratio(s.r_rms[kOurs], s.sigma_r_rms);
  return j;
}

// Writes frames [0, n) of a detections log per node, cycling through the
// frame sets; returns the paths.
std::vector<std::string> WriteLogs(const std::filesystem::path& dir,
                                   const std::string& tag,
                                   const std::vector<std::string>& cameras,
                                   const std::vector<FrameSet>& sets, int n,
                                   long long* rows) {
  std::vector<std::string> paths;
  *rows = 0;
  for (size_t c = 0; c < cameras.size(); ++c) {
    paths.push_back((dir / ("detections_" + tag + "_" + cameras[c] + ".csv")).string());
    DetectionsWriter writer(paths.back());
    for (int f = 0; f < n; ++f) {
      const CameraDetections& image = sets[f % sets.size()].images[c];
      if (image.status != CameraDetections::Status::kOk) continue;
      for (Detection d : image.blobs) {
        d.frame = f;
        writer.Write(d);
        ++*rows;
      }
    }
    writer.Close();
  }
  return paths;
}

Dataset SequenceDataset(const std::vector<std::string>& cameras, int n) {
  Dataset dataset;
  dataset.cameras = cameras;
  for (int f = 0; f < n; ++f) {
    FrameInfo info;
    info.frame = f;
    info.time = f / 30.0;
    // Tags as a probing run has them (45 frames a direction, 8 directions,
    // 3 repeats, 2 positions), so that a long run's memory counts them.
    const int stop = f / 45;
    info.tags = {{"position", TagValue::Integer(stop / 24 % 2 + 1)},
                 {"repeat", TagValue::Integer(stop / 8 % 3 + 1)},
                 {"direction", TagValue::Integer(stop % 8 + 1)}};
    dataset.frames.push_back(info);
  }
  return dataset;
}

void Progress(const char* stage, int done, int total) {
  std::fprintf(stderr, "\rbench track: %s %d/%d   ", stage, done, total);
  if (done >= total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

namespace fs = std::filesystem;

// The simulated cell: the cube and the artefact, the true network, its cameras.
struct BenchCell {
  std::vector<ObjectModel> objects;
  Network network;
  std::vector<std::string> camera_ids;

  int n_objects() const { return static_cast<int>(objects.size()); }
  int n_cameras() const { return static_cast<int>(camera_ids.size()); }
};

// The cell of options.cameras cameras and options.seed, with both objects.
BenchCell MakeBenchCell(const TrackBenchOptions& options) {
  BenchCell cell;
  cell.objects = {DefaultCube(), DefaultArtefact()};
  CellOptions cell_options;
  cell_options.num_cameras = options.cameras;
  cell_options.seed = options.seed;
  cell.network = MakeCell(cell_options);
  for (const NetworkCamera& c : cell.network.cameras) {
    cell.camera_ids.push_back(c.camera.id);
  }
  return cell;
}

// The same tracker with every fit posed to Ceres (PoseSolver::kCeres).
TrackOptions CeresFitOptions() {
  TrackOptions o;
  o.refine.solver = PoseSolver::kCeres;
  return o;
}

// What `retrotrack track` runs on images.
PipelineOptions BenchPipelineOptions() {
  PipelineOptions pipeline;
  pipeline.detect.keep_rejected = true;
  return pipeline;
}

// Section 1's figures: totals over the frame sets (ms), the blobs, and every
// method's pose outcomes, outcomes[method][frame * n_objects + object].
struct FrameSetResults {
  std::vector<FrameSet> sets;
  std::vector<PoseOutcome> outcomes[kNumMethods];
  double detect_ms = 0, name_ms = 0, track_ms = 0, simple_ms = 0, opencv_ms = 0,
         ceres_ms = 0;
  long long blobs = 0, named = 0;
};

// Sections 1 and 4: renders each frame set, detects and names it as the frame
// pipeline does and tracks it by every method; the images go with the object.
class FrameSetBench {
 public:
  FrameSetBench(const TrackBenchOptions& options, const BenchCell& cell);

  // Renders, detects, names, tracks and scores every frame set.
  FrameSetResults Run();

 private:
  void Render(int f, FrameSet* set);
  void DetectAndName(int f, FrameSet* set);
  void TrackAndScore(int f, const FrameSet& set);

  const TrackBenchOptions& options_;
  const BenchCell& cell_;
  std::vector<std::unique_ptr<ImageRenderer>> renderers_;  // one per pool slot
  PipelineOptions pipeline_;
  DetectWorkspace workspace_;
  std::vector<std::unique_ptr<TargetIdentifier>> identifiers_;  // one per camera
  FrameTracker tracker_, simple_, by_ceres_;
  std::vector<Image> images_;
  std::vector<std::vector<TruthImagePoint>> truth_;
  FrameTrack track_;
  FrameSetResults results_;
};

FrameSetBench::FrameSetBench(const TrackBenchOptions& options, const BenchCell& cell)
    : options_(options),
      cell_(cell),
      renderers_([] {
        std::vector<std::unique_ptr<ImageRenderer>> renderers;
        for (int s = 0; s < GlobalThreadPool().num_threads(); ++s) {
          renderers.push_back(std::make_unique<ImageRenderer>(RenderOptions()));
        }
        return renderers;
      }()),
      pipeline_(BenchPipelineOptions()),
      identifiers_([&] {
        std::vector<std::unique_ptr<TargetIdentifier>> identifiers;
        for (int c = 0; c < cell.n_cameras(); ++c) {
          identifiers.push_back(
              std::make_unique<TargetIdentifier>(cell.objects, pipeline_.identify));
        }
        return identifiers;
      }()),
      tracker_(cell.objects, cell.network, cell.camera_ids, TrackOptions()),
      simple_(cell.objects, cell.network, cell.camera_ids, SimpleJointFitOptions()),
      by_ceres_(cell.objects, cell.network, cell.camera_ids, CeresFitOptions()),
      images_(cell.n_cameras()),
      truth_(cell.n_cameras()) {}

FrameSetResults FrameSetBench::Run() {
  results_.sets.resize(options_.frames);
  for (auto& o : results_.outcomes) {
    o.resize(static_cast<size_t>(options_.frames) * cell_.n_objects());
  }
  for (int f = 0; f < options_.frames; ++f) {
    FrameSet& set = results_.sets[f];
    Render(f, &set);
    DetectAndName(f, &set);
    TrackAndScore(f, set);
    Progress("rendered, detected, named and tracked frame sets", f + 1,
             options_.frames);
  }
  return std::move(results_);
}

// Frame set f's poses, drawn from its seed, rendered by every camera on the pool.
void FrameSetBench::Render(int f, FrameSet* set) {
  std::mt19937_64 rng(options_.seed * 1000003ULL + static_cast<uint64_t>(f));
  set->T_world_object = RandomScenePoses(rng);
  std::vector<uint64_t> seeds(cell_.n_cameras());
  for (uint64_t& s : seeds) s = rng();
  std::vector<SceneObject> scene;
  for (int o = 0; o < cell_.n_objects(); ++o) {
    scene.push_back({&cell_.objects[o], set->T_world_object[o]});
  }
  GlobalThreadPool().ParallelFor(cell_.n_cameras(), [&](int c, int slot) {
    const NetworkCamera& camera = cell_.network.cameras[c];
    truth_[c].clear();
    renderers_[slot]->Render(camera.camera, camera.T_camera_world, scene, f, seeds[c],
                             &images_[c], &truth_[c]);
  });
}

// The time of detection and naming as the frame pipeline calls them, on this
// thread, and the blobs and names they give.
void FrameSetBench::DetectAndName(int f, FrameSet* set) {
  const int n_cameras = cell_.n_cameras();
  FrameInfo info;
  info.frame = f;
  FrameResult result;
  result.frame = &info;
  result.images.resize(n_cameras);
  for (int c = 0; c < n_cameras; ++c) {
    CameraImage& im = result.images[c];
    const Clock::time_point t0 = Clock::now();
    DetectBlobs(images_[c], pipeline_.detect, &workspace_, &im.blobs);
    const Clock::time_point t1 = Clock::now();
    im.names = identifiers_[c]->Identify(images_[c], &im.blobs,
                                         &cell_.network.cameras[c].camera, &im.stats);
    const Clock::time_point t2 = Clock::now();
    im.status = CameraImage::Status::kOk;
    im.width = images_[c].width;
    im.height = images_[c].height;
    results_.detect_ms += Ms(t0, t1);
    results_.name_ms += Ms(t1, t2);
  }
  ToDetections(result, cell_.camera_ids, &set->images);
  for (const CameraDetections& image : set->images) {
    results_.blobs += static_cast<long long>(image.blobs.size());
    for (const Detection& d : image.blobs) results_.named += !d.name.empty();
  }
}

// The time of each method on the named frame set and its errors against the
// truth.
void FrameSetBench::TrackAndScore(int f, const FrameSet& set) {
  const int n_objects = cell_.n_objects();
  auto& outcomes = results_.outcomes;
  const auto score = [&](Method m, int o, bool ok, const Rigid3d& T) {
    PoseOutcome& p = outcomes[m][static_cast<size_t>(f) * n_objects + o];
    p.ok = ok;
    if (!ok) return;
    p.t_err_mm = (T.translation - set.T_world_object[o].translation).norm();
    p.r_err_deg = RotationAngleDeg(T.rotation, set.T_world_object[o].rotation);
  };
  Clock::time_point t0 = Clock::now();
  tracker_.Track(set.images, &track_);
  results_.track_ms += Ms(t0, Clock::now());
  for (int o = 0; o < n_objects; ++o) {
    const TrackedObject& t = track_.objects[o];
    score(kOurs, o, t.ok(), t.T_world_object);
    PoseOutcome& p = outcomes[kOurs][static_cast<size_t>(f) * n_objects + o];
    p.sigma_t_mm = t.sigma_t_mm;
    p.sigma_r_deg = t.sigma_r_deg;
  }
  t0 = Clock::now();
  by_ceres_.Track(set.images, &track_);
  results_.ceres_ms += Ms(t0, Clock::now());
  for (int o = 0; o < n_objects; ++o) {
    score(kCeres, o, track_.objects[o].ok(), track_.objects[o].T_world_object);
  }
  t0 = Clock::now();
  simple_.Track(set.images, &track_);
  results_.simple_ms += Ms(t0, Clock::now());
  for (int o = 0; o < n_objects; ++o) {
    score(kSimple, o, track_.objects[o].ok(), track_.objects[o].T_world_object);
  }
  t0 = Clock::now();
  for (int o = 0; o < n_objects; ++o) {
    Rigid3d T;
    const bool ok =
        SingleCameraPnP(cell_.objects[o], cell_.network.cameras, set.images, &T);
    score(kOpenCv, o, ok, T);
  }
  results_.opencv_ms += Ms(t0, Clock::now());
}

// Section 1: the cost of tracking per frame set against detection and naming.
void PrintCost(const TrackBenchOptions& options, const BenchCell& cell,
               const FrameSetResults& r) {
  const double n_sets = options.frames;
  const int n_cameras = cell.n_cameras();
  const double detect_name_ms = (r.detect_ms + r.name_ms) / n_sets;
  std::printf(
      "bench track: %d frame sets x %d cameras (cube + artefact at random poses, "
      "rendered 5 MP views with glints, the true network), %.1f blobs per image, %.1f "
      "named\n",
      options.frames, n_cameras, r.blobs / (n_sets * n_cameras),
      r.named / (n_sets * n_cameras));
  std::printf("\n1. cost per frame set, one thread (issue 12: tracking <= 20%%)\n");
  std::printf("  detection (DetectBlobs)          %9.3f ms\n", r.detect_ms / n_sets);
  std::printf("  naming (TargetIdentifier)        %9.3f ms\n", r.name_ms / n_sets);
  std::printf("  detection + naming               %9.3f ms\n", detect_name_ms);
  std::printf(
      "  tracking (FrameTracker::Track)   %9.3f ms = %.2f%% of detection + naming\n",
      r.track_ms / n_sets, 100.0 * Ratio(r.track_ms / n_sets, detect_name_ms));
  std::printf(
      "  peers: the same with Ceres' fits %.3f ms (%.2fx), simple joint fit %.3f ms, "
      "OpenCV best camera %.3f ms\n",
      r.ceres_ms / n_sets, Ratio(r.ceres_ms, r.track_ms), r.simple_ms / n_sets,
      r.opencv_ms / n_sets);
}

// Section 1 in the JSON line.
nlohmann::json CostJson(const TrackBenchOptions& options, const FrameSetResults& r) {
  const double n_sets = options.frames;
  const double detect_name_ms = (r.detect_ms + r.name_ms) / n_sets;
  nlohmann::json j = {
      {"detect_ms", r.detect_ms / n_sets},
      {"name_ms", r.name_ms / n_sets},
      {"detect_name_ms", detect_name_ms},
      {"track_ms", r.track_ms / n_sets},
      {"track_over_detect_name", Ratio(r.track_ms / n_sets, detect_name_ms)},
      {"ceres_fits_ms", r.ceres_ms / n_sets},
      {"simple_joint_fit_ms", r.simple_ms / n_sets},
      {"opencv_best_camera_ms", r.opencv_ms / n_sets}};
  return j;
}

// Section 2's figures: the detections log of log_frames frames, read and
// tracked on one thread, and run through TrackSequence on the pool.
struct LogResults {
  std::vector<std::string> logs;          // one per node
  std::vector<std::string> object_files;  // the objects, for TrackSequence and 3
  int frames = 0;
  long long rows = 0;
  double index_ms = 0, read_ms = 0, track_ms = 0;
  int objects_ok = 0;  // summed over the frames
  int sequence_threads = 0;
  double sequence_ms = 0;
  long long sequence_rows = 0;

  double loop_ms() const { return index_ms + read_ms + track_ms; }
};

// Section 2 on one thread: indexing the logs, then reading each frame
// (DetectionsFrameReader) and tracking it (FrameTracker).
void TrackLogOneThread(const BenchCell& cell, LogResults* log) {
  const int n_log = log->frames;
  std::vector<CameraDetections> frame;
  FrameTrack track;
  const Clock::time_point t0 = Clock::now();
  DetectionsFrameReader reader(log->logs, cell.camera_ids);
  log->index_ms = Ms(t0, Clock::now());
  FrameTracker log_tracker(cell.objects, cell.network, cell.camera_ids, TrackOptions());
  for (int f = 0; f < n_log; ++f) {
    const Clock::time_point a = Clock::now();
    reader.Read(f, &frame);
    const Clock::time_point b = Clock::now();
    log_tracker.Track(frame, &track);
    const Clock::time_point c = Clock::now();
    log->read_ms += Ms(a, b);
    log->track_ms += Ms(b, c);
    for (const TrackedObject& t : track.objects) log->objects_ok += t.ok();
    if ((f + 1) % 200 == 0 || f + 1 == n_log) {
      Progress("log frames tracked", f + 1, n_log);
    }
  }
}

// Section 2 on the pool: the time of TrackSequence::RunDetections on the logs,
// rows to a sink that drops them.
void TrackLogOnPool(const BenchCell& cell, const fs::path& work, LogResults* log) {
  for (const ObjectModel& o : cell.objects) {
    log->object_files.push_back((work / (o.name + ".json")).string());
    WriteObjectFile(log->object_files.back(), o);
  }
  const Dataset log_dataset = SequenceDataset(cell.camera_ids, log->frames);
  TrackSequence sequence(log_dataset, cell.objects, log->object_files, cell.network,
                         TrackSequenceOptions());
  log->sequence_threads = GlobalThreadPool().num_threads();
  const Clock::time_point t0 = Clock::now();
  sequence.RunDetections(log->logs,
                         [&](const FrameInfo&, const std::vector<PoseRecord>& rows) {
                           log->sequence_rows += static_cast<long long>(rows.size());
                         });
  log->sequence_ms = Ms(t0, Clock::now());
}

// Section 2: writes the detections log (one file per node, the frame sets
// cycled) and measures the frame sets/s from it.
LogResults RunLogBench(const TrackBenchOptions& options, const BenchCell& cell,
                       const std::vector<FrameSet>& sets, const fs::path& work) {
  LogResults log;
  log.frames = options.log_frames;
  log.logs = WriteLogs(work, std::to_string(options.log_frames), cell.camera_ids, sets,
                       options.log_frames, &log.rows);
  TrackLogOneThread(cell, &log);
  TrackLogOnPool(cell, work, &log);
  return log;
}

// Section 2: frame sets/s from a detections log, split into its stages.
void PrintLogBench(const BenchCell& cell, const LogResults& log) {
  const int n_log = log.frames;
  std::printf(
      "\n2. from a detections log: %d frames (the frame sets cycled), %d logs (one per "
      "node), %lld rows (issue 12: >= 500 frame sets/s on one core)\n",
      n_log, cell.n_cameras(), log.rows);
  std::printf("  one thread, DetectionsFrameReader + FrameTracker:\n");
  std::printf("    indexing the logs   %9.1f ms (%.3f ms per frame)\n", log.index_ms,
              log.index_ms / n_log);
  std::printf("    reading frames      %9.1f ms (%.3f ms per frame)\n", log.read_ms,
              log.read_ms / n_log);
  std::printf("    tracking            %9.1f ms (%.3f ms per frame)\n", log.track_ms,
              log.track_ms / n_log);
  std::printf(
      "    %.0f frame sets/s (reading alone %.0f /s, tracking alone %.0f /s); %.2f of "
      "%d objects ok per frame\n",
      1e3 * n_log / log.loop_ms(), 1e3 * n_log / (log.index_ms + log.read_ms),
      1e3 * n_log / log.track_ms, double(log.objects_ok) / n_log, cell.n_objects());
  std::printf(
      "  TrackSequence::RunDetections on %d thread(s), rows to a sink that drops them: "
      "%.0f frame sets/s (%lld pose rows)\n",
      log.sequence_threads, 1e3 * n_log / log.sequence_ms, log.sequence_rows);
}

// Section 2 in the JSON line.
nlohmann::json LogJson(const LogResults& log) {
  const int n_log = log.frames;
  nlohmann::json j = {{"frames", n_log},
                      {"rows", log.rows},
                      {"index_ms", log.index_ms},
                      {"read_ms", log.read_ms},
                      {"track_ms", log.track_ms},
                      {"frames_per_s", 1e3 * n_log / log.loop_ms()},
                      {"read_frames_per_s", 1e3 * n_log / (log.index_ms + log.read_ms)},
                      {"track_frames_per_s", 1e3 * n_log / log.track_ms},
                      {"objects_ok_per_frame", double(log.objects_ok) / n_log},
                      {"sequence_threads", log.sequence_threads},
                      {"sequence_frames_per_s", 1e3 * n_log / log.sequence_ms}};
  return j;
}

// One child `retrotrack track --detections` of section 3.
struct MemoryRun {
  int frames = 0;
  long long rows = 0;  // of its logs
  ChildRun run;
  std::string summary;
};

// Section 3's figures: the short and the long run, the bare executable.
struct MemoryResults {
  std::vector<MemoryRun> runs;  // short_frames, then log_frames; empty: not run
  long bare_kb = 0;
  long launcher_kb = 0;  // the launcher's resident set at its fork
  int status = 0;        // 1 when a child failed
};

// What section 3's children are run from.
struct MemoryBenchInputs {
  const TrackBenchOptions& options;
  const BenchCell& cell;
  const std::vector<FrameSet>& sets;  // for the short sequence's logs
  const LogResults& log;              // the long sequence's logs, the objects
  const fs::path& work;
  ChildLauncher* launcher;
};

// The peak memory of `retrotrack track DIR --detections ...` on n frames (the
// long log, or a log of n frames written here), as a child process.
MemoryRun RunTrackChild(const MemoryBenchInputs& in, const std::string& network_file,
                        int n) {
  const fs::path dir = in.work / ("sequence_" + std::to_string(n));
  fs::create_directories(dir);
  WriteDatasetFile((dir / "dataset.json").string(),
                   SequenceDataset(in.cell.camera_ids, n));
  MemoryRun m;
  m.frames = n;
  m.rows = in.log.rows;
  const std::vector<std::string> run_logs =
      n == in.options.log_frames
          ? in.log.logs
          : WriteLogs(dir, std::to_string(n), in.cell.camera_ids, in.sets, n, &m.rows);
  std::vector<std::string> argv = {in.options.executable, "track", dir.string(),
                                   "--network", network_file};
  for (const std::string& f : in.log.object_files) {
    argv.push_back("--object");
    argv.push_back(f);
  }
  argv.push_back("--out");
  argv.push_back((dir / "poses.csv").string());
  for (const std::string& l : run_logs) {
    argv.push_back("--detections");
    argv.push_back(l);
  }
  for (const char* a : {"--threads", "1", "--quiet"}) argv.push_back(a);
  const std::string output = (dir / "track.out").string();
  std::fprintf(stderr, "bench track: retrotrack track --detections, %d frames\n", n);
  m.run = in.launcher->Run(argv, output);
  m.summary = LastLine(output);
  if (m.run.exit_code != 0) {
    std::fprintf(stderr, "bench track: `%s track` on %d frames exited with %d: %s\n",
                 in.options.executable.c_str(), n, m.run.exit_code, m.summary.c_str());
  }
  return m;
}

// Section 3: the peak memory of the short and the long run and of the bare
// executable (`--version`: shared libraries and static data, every run's floor).
MemoryResults RunMemoryBench(const MemoryBenchInputs& in) {
  MemoryResults memory;
  const std::string network_file = (in.work / "network.json").string();
  WriteNetworkFile(network_file, in.cell.network);
  for (int n : {in.options.short_frames, in.options.log_frames}) {
    memory.runs.push_back(RunTrackChild(in, network_file, n));
    if (memory.runs.back().run.exit_code != 0) memory.status = 1;
  }
  memory.bare_kb = in.launcher
                       ->Run({in.options.executable, "--version"},
                             (in.work / "version.out").string())
                       .max_rss_kb;
  memory.launcher_kb = in.launcher->rss_at_fork_kb();
  return memory;
}

// Section 3: the peaks, their ratio, and the same above the bare executable.
void PrintMemory(const TrackBenchOptions& options, const MemoryResults& memory) {
  const std::vector<MemoryRun>& runs = memory.runs;
  const long bare_kb = memory.bare_kb;
  std::printf(
      "\n3. peak memory of `retrotrack track DATASET --detections LOG... --threads "
      "1` "
      "(child's ru_maxrss; issue 12: %d frames within 10%% of %d)\n",
      options.log_frames, options.short_frames);
  for (const MemoryRun& m : runs) {
    std::printf(
        "  %5d frames (%lld log rows): %8.1f MB peak, %.2f s wall, %.2f s cpu (%.0f "
        "frames/s with startup)\n",
        m.frames, m.rows, m.run.max_rss_kb / 1024.0, m.run.wall_s, m.run.cpu_s,
        m.run.wall_s > 0 ? m.frames / m.run.wall_s : 0.0);
    std::printf("         %s\n", m.summary.c_str());
  }
  std::printf("  ratio %d / %d frames: %.3f\n", options.log_frames,
              options.short_frames,
              Ratio(runs[1].run.max_rss_kb, runs[0].run.max_rss_kb));
  std::printf(
      "  above the bare executable (`%s --version`: %.1f MB peak, mostly shared "
      "libraries): %+.1f MB and %+.1f MB, ratio %.3f\n",
      options.executable.c_str(), bare_kb / 1024.0,
      (runs[0].run.max_rss_kb - bare_kb) / 1024.0,
      (runs[1].run.max_rss_kb - bare_kb) / 1024.0,
      Ratio(runs[1].run.max_rss_kb - bare_kb, runs[0].run.max_rss_kb - bare_kb));
  std::printf("  (children forked from a launcher of %.1f MB, forked at the start)\n",
              memory.launcher_kb / 1024.0);
}

// Section 3 in the JSON line.
nlohmann::json MemoryJson(const MemoryResults& memory) {
  const std::vector<MemoryRun>& runs_in = memory.runs;
  const long bare_kb = memory.bare_kb;
  nlohmann::json runs = nlohmann::json::array();
  for (const MemoryRun& m : runs_in) {
    runs.push_back({{"frames", m.frames},
                    {"max_rss_kb", m.run.max_rss_kb},
                    {"wall_s", m.run.wall_s},
                    {"cpu_s", m.run.cpu_s},
                    {"exit_code", m.run.exit_code}});
  }
  nlohmann::json j = {
      {"runs", runs},
      {"ratio", Ratio(runs_in[1].run.max_rss_kb, runs_in[0].run.max_rss_kb)},
      {"bare_executable_max_rss_kb", bare_kb},
      {"ratio_above_bare",
       Ratio(runs_in[1].run.max_rss_kb - bare_kb, runs_in[0].run.max_rss_kb - bare_kb)},
      {"launcher_rss_kb", memory.launcher_kb}};
  return j;
}

// Section 4's figures: both objects, then each.
struct AccuracyResults {
  ErrorStats all;
  std::vector<ErrorStats> per_object;  // in the objects' order
};

// Section 4: RMS pose errors against the truth over the poses all methods gave.
AccuracyResults ScoreAccuracy(const BenchCell& cell, const FrameSetResults& r) {
  const int n_objects = cell.n_objects();
  AccuracyResults a;
  a.all = Errors(r.outcomes, [](size_t) { return true; });
  for (int o = 0; o < n_objects; ++o) {
    a.per_object.push_back(Errors(
        r.outcomes, [&](size_t i) { return static_cast<int>(i % n_objects) == o; }));
  }
  return a;
}

// Section 4: the accuracy tables, both objects and then each.
void PrintAccuracy(const TrackBenchOptions& options, const BenchCell& cell,
                   const AccuracyResults& a) {
  std::printf(
      "\n4. accuracy against the truth (origin translation error, rotation angle; RMS "
      "over the poses all three methods give)\n");
  PrintErrors("both objects", a.all, options.frames * cell.n_objects());
  for (int o = 0; o < cell.n_objects(); ++o) {
    PrintErrors(cell.objects[o].name.c_str(), a.per_object[o], options.frames);
  }
}

// Everything the bench measured, for the JSON line.
struct TrackBenchResults {
  const BenchCell& cell;
  const FrameSetResults& frame_sets;
  const LogResults& log;
  const MemoryResults& memory;
  const AccuracyResults& accuracy;
  double seconds;
};

// All four sections as one JSON object on the last line.
void PrintJson(const TrackBenchOptions& options, const TrackBenchResults& r) {
  nlohmann::json j;
  j["frame_sets"] = options.frames;
  j["cameras"] = r.cell.n_cameras();
  j["seed"] = options.seed;
  j["cost"] = CostJson(options, r.frame_sets);
  j["log"] = LogJson(r.log);
  if (!r.memory.runs.empty()) j["memory"] = MemoryJson(r.memory);
  j["accuracy"] = ErrorsJson(r.accuracy.all);
  for (int o = 0; o < r.cell.n_objects(); ++o) {
    j["accuracy"]["by_object"][r.cell.objects[o].name] =
        ErrorsJson(r.accuracy.per_object[o]);
  }
  j["seconds"] = r.seconds;
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void TrackBenchOptions::Check() const {
  CHECK_OPTION("TrackBenchOptions", frames, frames > 0);
  CHECK_OPTION("TrackBenchOptions", cameras, cameras > 0);
  CHECK_OPTION("TrackBenchOptions", log_frames, log_frames > 0);
  CHECK_OPTION("TrackBenchOptions", short_frames, short_frames > 0);
}

int RunTrackBench(const TrackBenchOptions& options) {
  options.Check();
  const Clock::time_point start = Clock::now();
  // Before anything is allocated or a thread started (see ChildLauncher).
  std::unique_ptr<ChildLauncher> launcher;
  if (options.memory) launcher = std::make_unique<ChildLauncher>();
  const WorkDir work(options.work_dir, "retrotrack_bench_track");
  const BenchCell cell = MakeBenchCell(options);

  // 1 and 4: render, detect, name and track each frame set; the rendered
  // images go with the FrameSetBench.
  const FrameSetResults frame_sets = FrameSetBench(options, cell).Run();
  PrintCost(options, cell, frame_sets);

  // 2: a detections log of log_frames frames, one file per node.
  const LogResults log = RunLogBench(options, cell, frame_sets.sets, work.path());
  PrintLogBench(cell, log);

  // 3: `retrotrack track --detections` as a child, short and long.
  MemoryResults memory;
  if (options.memory) {
    memory = RunMemoryBench(
        {options, cell, frame_sets.sets, log, work.path(), launcher.get()});
    PrintMemory(options, memory);
  }

  // 4: accuracy against the truth.
  const AccuracyResults accuracy = ScoreAccuracy(cell, frame_sets);
  PrintAccuracy(options, cell, accuracy);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  std::printf("\nbench track: %.1f s\n", seconds);

  if (options.json) {
    PrintJson(options, {cell, frame_sets, log, memory, accuracy, seconds});
  }
  return memory.status;
}

}  // namespace retrotrack
