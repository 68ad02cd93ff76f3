#include "bench/detect_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "bench/opencv_peers.h"
#include "modules/detect/detect.h"
#include "modules/sim/cell.h"
#include "modules/sim/render.h"
#include "modules/sim/target_field.h"

namespace retrotrack {

namespace {

using Clock = std::chrono::steady_clock;

cv::Mat AsMat(const Image& image) {
  return image.bits == 8 ? cv::Mat(image.height, image.width, CV_8U,
                                   const_cast<uint8_t*>(image.data8.data()))
                         : cv::Mat(image.height, image.width, CV_16U,
                                   const_cast<uint16_t*>(image.data16.data()));
}

Camera BenchCamera() {
  CellOptions cell;
  cell.num_cameras = 1;
  Camera c = MakeCell(cell).cameras[0].camera;
  return c;
}

struct Errors {
  std::vector<double> isolated;  // radial error of found isolated targets
  std::vector<double> all;       // radial error of every matched target
  int isolated_total = 0, isolated_found = 0;
  int matched = 0, truth = 0;
  int false_streak_hot = 0, false_glint = 0, false_other = 0;
  bool verbose = false;  // print missed isolated targets

  double Rms(const std::vector<double>& e) const {
    double s = 0;
    for (double v : e) s += v * v;
    return e.empty() ? 0 : std::sqrt(s / e.size());
  }
  double Percentile(std::vector<double> e, double p) const {
    if (e.empty()) return 0;
    std::sort(e.begin(), e.end());
    return e[std::min(e.size() - 1, static_cast<size_t>(p * e.size()))];
  }
};

double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = ab.squaredNorm() > 0
                       ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0)
                       : 0;
  return (a + t * ab - p).norm();
}

// Whether no other target lies within 2.5 mean diameters + 4 px of target i.
bool IsIsolated(const std::vector<TruthImagePoint>& truth, size_t i) {
  const Eigen::Vector2d t(truth[i].u, truth[i].v);
  for (size_t j = 0; j < truth.size(); ++j) {
    if (j == i) continue;
    const double gap = (Eigen::Vector2d(truth[j].u, truth[j].v) - t).norm();
    if (gap < 2.5 * 0.5 * (truth[i].diameter_px + truth[j].diameter_px) + 4)
      return false;
  }
  return true;
}

// Matches detections to truth: a truth target is found by the nearest
// detection within min(1 px, d / 4) (IsIsolated tells the isolated ones).
// Detections that are no truth target's nearest within max(1.5 px, d / 2)
// are false positives, classified by the nearest distractor.
void Score(const std::vector<TruthImagePoint>& truth,
           const std::vector<Eigen::Vector2d>& found,
           const std::vector<Distractor>& distractors, Errors* errors) {
  std::vector<bool> used(found.size(), false);
  for (size_t i = 0; i < truth.size(); ++i) {
    const Eigen::Vector2d t(truth[i].u, truth[i].v);
    const bool isolated = IsIsolated(truth, i);
    int best = -1;
    double best_d = 1e9;
    for (size_t k = 0; k < found.size(); ++k) {
      const double d = (found[k] - t).norm();
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(k);
      }
    }
    ++errors->truth;
    if (isolated) ++errors->isolated_total;
    if (best >= 0 && best_d < std::max(1.5, 0.5 * truth[i].diameter_px))
      used[best] = true;
    if (errors->verbose && isolated &&
        !(best >= 0 && best_d <= std::min(1.0, truth[i].diameter_px / 4))) {
      std::printf(
          "  missed isolated target at (%.2f, %.2f): diameter %.1f px, peak %.0f, view "
          "%.0f "
          "deg, nearest detection %.2f px\n",
          truth[i].u, truth[i].v, truth[i].diameter_px, truth[i].peak_dn,
          truth[i].view_angle_deg, best_d);
    }
    if (best >= 0 && best_d <= std::min(1.0, truth[i].diameter_px / 4)) {
      ++errors->matched;
      errors->all.push_back(best_d);
      if (isolated) {
        ++errors->isolated_found;
        errors->isolated.push_back(best_d);
      }
    }
  }
  for (size_t k = 0; k < found.size(); ++k) {
    if (used[k]) continue;
    double best = 1e9;
    const Distractor* kind = nullptr;
    for (const Distractor& d : distractors) {
      const double dist = DistanceToSegment(found[k], {d.u0, d.v0}, {d.u1, d.v1});
      if (dist < best) {
        best = dist;
        kind = &d;
      }
    }
    if (kind && best < 8 + 4 * kind->size_px) {
      if (kind->kind == Distractor::kGlint) {
        ++errors->false_glint;
      } else {
        ++errors->false_streak_hot;
      }
    } else {
      ++errors->false_other;
    }
  }
}

// Cramér-Rao bound of the centre of each isolated target: Fisher information
// sum_i (d mu_i / du)^2 / var_i over its window, with mu from noise-free
// renders shifted by +-delta (moving the principal point moves every image
// point by the same amount) and var_i = read^2 + signal / gain + 1/12.
std::vector<double> CramerRao(const Camera& camera, const ObjectModel& field,
                              const RenderOptions& noisy, uint64_t seed,
                              const std::vector<TruthImagePoint>& truth) {
  RenderOptions o = noisy;
  o.noise = false;
  o.distractors = false;
  o.bits = 16;
  ImageRenderer renderer(o);
  const double delta = 0.02;
  std::vector<Image> shifted(4);
  Image base;
  std::vector<TruthImagePoint> ignore;
  const std::vector<SceneObject> scene = {{&field, Rigid3d()}};
  renderer.Render(camera, Rigid3d(), scene, 0, seed, &base, &ignore);
  for (int k = 0; k < 4; ++k) {
    Camera c = camera;
    (k < 2 ? c.cx : c.cy) += (k % 2 == 0 ? delta : -delta);
    ignore.clear();
    renderer.Render(c, Rigid3d(), scene, 0, seed, &shifted[k], &ignore);
  }
  std::vector<double> bound(truth.size(), 0);
  for (size_t i = 0; i < truth.size(); ++i) {
    const int r = static_cast<int>(
        std::ceil(0.5 * truth[i].diameter_px + 4 * o.psf_sigma_px + 2));
    const int x0 = std::max(0, static_cast<int>(truth[i].u) - r);
    const int x1 = std::min(camera.width - 1, static_cast<int>(truth[i].u) + r);
    const int y0 = std::max(0, static_cast<int>(truth[i].v) - r);
    const int y1 = std::min(camera.height - 1, static_cast<int>(truth[i].v) + r);
    double fu = 0, fv = 0;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const size_t p = static_cast<size_t>(y) * camera.width + x;
        const double mu = base.data16[p] / 256.0;
        const double signal = std::max(0.0, mu - o.pedestal_dn);
        const double var =
            o.read_noise_dn * o.read_noise_dn + signal / o.electrons_per_dn + 1.0 / 12;
        if (mu >= 254.5) continue;  // saturated pixels carry no information
        const double du =
            (shifted[0].data16[p] - shifted[1].data16[p]) / 256.0 / (2 * delta);
        const double dv =
            (shifted[2].data16[p] - shifted[3].data16[p]) / 256.0 / (2 * delta);
        fu += du * du / var;
        fv += dv * dv / var;
      }
    }
    // Radial bound: sqrt(var_u + var_v).
    bound[i] = (fu > 0 && fv > 0) ? std::sqrt(1 / fu + 1 / fv) : 0;
  }
  return bound;
}

template <typename F>
double MedianMs(int repeats, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

struct Accuracy {
  Errors ours, cc, sbd;  // retrotrack, OpenCV threshold+cc, SimpleBlobDetector
  double crb_rms = 0;    // Cramér-Rao bound, radial RMS over isolated targets
  int targets = 0;
};

// Renders accuracy_images fields of targets with truth (noise, PSF and
// brightness drawn per image) and scores every method on them.
Accuracy MeasureAccuracy(const DetectBenchOptions& options, const Camera& camera) {
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> uni(0, 1);
  const DetectOptions detect_options;
  DetectWorkspace workspace;
  std::vector<Blob> blobs;
  Accuracy a;
  a.ours.verbose = options.verbose;
  std::vector<double> crb_isolated;  // bound of isolated targets
  for (int i = 0; i < options.accuracy_images; ++i) {
    TargetFieldOptions fo;
    fo.seed = options.seed * 1000 + i;
    const ObjectModel field = MakeTargetField(camera, fo);
    RenderOptions ro;
    ro.read_noise_dn = 1 + uni(rng);
    ro.psf_sigma_px = 0.5 + 0.5 * uni(rng);
    ro.reference_peak_dn = 150 + 60 * uni(rng);
    ro.glints_per_image = 4;
    ro.streaks_per_image = 1.5;
    ImageRenderer renderer(ro);
    Image image;
    std::vector<TruthImagePoint> truth;
    const uint64_t seed = options.seed * 7777 + i;
    renderer.Render(camera, Rigid3d(), {{&field, Rigid3d()}}, 0, seed, &image, &truth);
    a.targets += static_cast<int>(truth.size());
    DetectBlobs(image, detect_options, &workspace, &blobs);
    std::vector<Eigen::Vector2d> found;
    for (const Blob& b : blobs) found.emplace_back(b.u, b.v);
    Score(truth, found, renderer.distractors(), &a.ours);
    Score(truth, OpenCVThresholdCentroids(AsMat(image)), renderer.distractors(), &a.cc);
    Score(truth, OpenCVSimpleBlobs(AsMat(image)), renderer.distractors(), &a.sbd);
    const std::vector<double> bound = CramerRao(camera, field, ro, seed, truth);
    // The bound of isolated targets, in the same order as ours.isolated is
    // not kept; the RMS of the bound over isolated targets is what is
    // compared.
    for (size_t t = 0; t < truth.size(); ++t) {
      if (IsIsolated(truth, t) && bound[t] > 0) crb_isolated.push_back(bound[t]);
    }
  }
  double crb_rms = 0;
  for (double b : crb_isolated) crb_rms += b * b;
  a.crb_rms = crb_isolated.empty() ? 0 : std::sqrt(crb_rms / crb_isolated.size());
  return a;
}

void PrintAccuracy(const DetectBenchOptions& options, const Accuracy& a) {
  std::printf(
      "accuracy: %d renders of 2448x2048, %d targets (5-15 px, 1/5 in near pairs), "
      "read "
      "noise 1-2 DN, PSF 0.5-1 px, glints, streaks and hot pixels in every image\n",
      options.accuracy_images, a.targets);
  std::printf("  %-28s %9s %10s %10s %10s %8s %8s\n", "method", "isolated", "rms_px",
              "p99_px", "p99_all", "fp_shape", "fp_glint");
  auto row = [&](const char* name, const Errors& e) {
    std::printf("  %-28s %8.2f%% %10.4f %10.4f %10.4f %8d %8d\n", name,
                100.0 * e.isolated_found / std::max(1, e.isolated_total),
                e.Rms(e.isolated), e.Percentile(e.isolated, 0.99),
                e.Percentile(e.all, 0.99), e.false_streak_hot + e.false_other,
                e.false_glint);
  };
  row("retrotrack", a.ours);
  row("opencv threshold+cc+centroid", a.cc);
  row("opencv SimpleBlobDetector", a.sbd);
  std::printf(
      "  Cramér-Rao bound (radial rms over isolated targets): %.4f px; retrotrack / "
      "bound "
      "= %.2f\n",
      a.crb_rms, a.crb_rms > 0 ? a.ours.Rms(a.ours.isolated) / a.crb_rms : 0.0);
}

// Mean over images of the median time per call, ms.
struct Speed {
  double ours = 0, ours16 = 0, cc = 0, sbd = 0, floor = 0, floor16 = 0;
};

Speed MeasureSpeed(const DetectBenchOptions& options, const Camera& camera) {
  std::vector<Image> images8(options.speed_images), images16(options.speed_images);
  for (int i = 0; i < options.speed_images; ++i) {
    TargetFieldOptions fo;
    fo.seed = options.seed * 5000 + i;
    fo.neighbour_fraction = 0.1;
    const ObjectModel field = MakeTargetField(camera, fo);
    RenderOptions ro;
    std::vector<TruthImagePoint> truth;
    ImageRenderer r8(ro);
    r8.Render(camera, Rigid3d(), {{&field, Rigid3d()}}, 0, 99 + i, &images8[i], &truth);
    ro.bits = 16;
    ImageRenderer r16(ro);
    r16.Render(camera, Rigid3d(), {{&field, Rigid3d()}}, 0, 99 + i, &images16[i],
               &truth);
  }
  const DetectOptions detect_options;
  DetectWorkspace workspace;
  std::vector<Blob> blobs;
  Speed t;
  for (int i = 0; i < options.speed_images; ++i) {
    t.ours += MedianMs(options.repeats, [&] {
      DetectBlobs(images8[i], detect_options, &workspace, &blobs);
    });
    t.ours16 += MedianMs(options.repeats, [&] {
      DetectBlobs(images16[i], detect_options, &workspace, &blobs);
    });
    t.cc +=
        MedianMs(options.repeats, [&] { OpenCVThresholdCentroids(AsMat(images8[i])); });
    t.sbd += MedianMs(std::max(1, options.repeats / 2),
                      [&] { OpenCVSimpleBlobs(AsMat(images8[i])); });
    double mn, mx;
    t.floor +=
        MedianMs(options.repeats, [&] { cv::minMaxLoc(AsMat(images8[i]), &mn, &mx); });
    t.floor16 +=
        MedianMs(options.repeats, [&] { cv::minMaxLoc(AsMat(images16[i]), &mn, &mx); });
  }
  const double n = options.speed_images;
  for (double* v : {&t.ours, &t.ours16, &t.cc, &t.sbd, &t.floor, &t.floor16}) *v /= n;
  return t;
}

void PrintSpeed(const DetectBenchOptions& options, double mpix, const Speed& t) {
  std::printf(
      "\nspeed: one thread, %d renders of %.1f Mpix with about 50 targets and glints, "
      "median of %d runs\n",
      options.speed_images, mpix, options.repeats);
  std::printf("  %-34s %10s %10s %10s\n", "method", "ms/frame", "Mpix/s", "ratio");
  auto srow = [&](const char* name, double ms, double ref) {
    std::printf("  %-34s %10.3f %10.0f %10.2f\n", name, ms, mpix / ms * 1000, ms / ref);
  };
  srow("retrotrack 8-bit", t.ours, t.ours);
  srow("retrotrack 16-bit", t.ours16, t.ours);
  srow("opencv threshold+cc+centroid", t.cc, t.ours);
  srow("opencv SimpleBlobDetector", t.sbd, t.ours);
  srow("floor: cv::minMaxLoc 8-bit", t.floor, t.ours);
  srow("floor: cv::minMaxLoc 16-bit", t.floor16, t.ours);
}

nlohmann::json SummaryJson(double mpix, const Accuracy& a, const Speed& t) {
  const Errors& ours = a.ours;
  nlohmann::json j;
  j["mpix_per_s"] = mpix / t.ours * 1000;
  j["mpix_per_s_16bit"] = mpix / t.ours16 * 1000;
  j["rate_16_vs_8"] = t.ours / t.ours16;
  j["vs_opencv_cc"] = t.cc / t.ours;
  j["vs_opencv_sbd"] = t.sbd / t.ours;
  j["vs_floor"] = t.ours / t.floor;
  j["ms_per_frame"] = t.ours;
  j["isolated_found"] =
      static_cast<double>(ours.isolated_found) / std::max(1, ours.isolated_total);
  j["rms_px"] = ours.Rms(ours.isolated);
  j["opencv_cc_rms_px"] = a.cc.Rms(a.cc.isolated);
  j["opencv_sbd_rms_px"] = a.sbd.Rms(a.sbd.isolated);
  j["rms_vs_opencv_cc"] =
      ours.Rms(ours.isolated) / std::max(1e-12, a.cc.Rms(a.cc.isolated));
  j["crb_px"] = a.crb_rms;
  j["rms_vs_crb"] = a.crb_rms > 0 ? ours.Rms(ours.isolated) / a.crb_rms : 0.0;
  j["p99_all_px"] = ours.Percentile(ours.all, 0.99);
  j["false_positive_rate"] =
      static_cast<double>(ours.false_streak_hot + ours.false_other) /
      std::max(1, ours.truth);
  return j;
}

}  // namespace

int RunDetectBench(const DetectBenchOptions& options) {
  const Camera camera = BenchCamera();
  const Accuracy accuracy = MeasureAccuracy(options, camera);
  PrintAccuracy(options, accuracy);
  const Speed speed = MeasureSpeed(options, camera);
  const double mpix = camera.width * camera.height / 1e6;
  PrintSpeed(options, mpix, speed);
  if (options.json) {
    std::printf("%s\n", SummaryJson(mpix, accuracy, speed).dump().c_str());
  }
  return 0;
}

}  // namespace retrotrack
