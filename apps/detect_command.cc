// retrotrack detect DATASET --out detections.csv [--object FILE]... [--network FILE]
//
// Streams the dataset frame by frame: the cameras of a frame are detected in
// parallel (one workspace and one target identifier per thread), the rows go
// to the log in frame and camera order, and nothing is kept once written.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <thread>

#include "apps/command.h"
#include "apps/commands.h"
#include "modules/codes/identify.h"
#include "modules/core/dataset.h"
#include "modules/core/detections.h"
#include "modules/core/errors.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/detect/detect.h"
#include "modules/image/image.h"

namespace retrotrack {

namespace {

struct DetectWorker {
  DetectWorkspace workspace;
  Image image;
  std::vector<Blob> blobs;
  std::unique_ptr<TargetIdentifier> identifier;
};

struct ImageResult {
  bool present = false;
  std::string error;  // unreadable or wrongly sized image
  std::vector<Blob> blobs;
  std::vector<std::string> names;
  int width = 0, height = 0;
};

}  // namespace

int RunDetect(int argc, char** argv) {
  CLI::App app(
      "Detect retro-reflective targets in every image of a dataset and name them",
      "retrotrack detect");
  std::string dataset_path, out_path, network_path, rejected_path;
  std::vector<std::string> object_files;
  int threads = 0;
  bool quiet = false;
  DetectOptions options;
  app.add_option("DATASET", dataset_path, "dataset folder (or its dataset.json)")
      ->required();
  app.add_option("--out", out_path, "detections log to write (CSV)")->required();
  app.add_option("--object", object_files,
                 "object files whose coded tiles name the targets");
  app.add_option(
      "--network", network_path,
      "camera network: intrinsics for naming (without it a pinhole is estimated)");
  app.add_option("--rejected", rejected_path,
                 "also write rejected blobs with the reason (CSV, for debugging)");
  app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_option("--threshold-sigma", options.threshold_sigma,
                 "threshold above background")
      ->capture_default_str();
  app.add_option("--gain", options.gain_e_per_dn,
                 "conversion gain e-/DN for the centre's sigma (0: read noise only)")
      ->capture_default_str();
  app.add_flag("--fit", options.fit_model,
               "refine centres by a blurred-ellipse fit (slower)");
  app.add_flag("--quiet", quiet, "no progress on stderr");

  return RunCommand(app, argc, argv, [&]() {
    options.Check();
    // Naming splits merged blobs, so it needs the rejected ones too.
    options.keep_rejected = !rejected_path.empty() || !object_files.empty();
    const Dataset dataset = ReadDataset(dataset_path);
    std::vector<ObjectModel> objects;
    for (const std::string& f : object_files) objects.push_back(ReadObjectFile(f));
    std::map<std::string, const NetworkCamera*> cameras_by_id;
    Network network;
    if (!network_path.empty()) {
      network = ReadNetworkFile(network_path);
      for (const NetworkCamera& c : network.cameras) cameras_by_id[c.camera.id] = &c;
      for (const std::string& id : dataset.cameras) {
        if (!cameras_by_id.count(id)) {
          throw InputError(network_path + ": camera '" + id +
                           "' of the dataset is missing");
        }
      }
    }
    if (!objects.empty() && network_path.empty() && !quiet) {
      std::fprintf(
          stderr,
          "retrotrack detect: naming without --network: each image's pinhole is "
          "estimated, its distortion ignored; about 2%% fewer targets are named\n");
    }
    const int n_cameras = static_cast<int>(dataset.cameras.size());
    int n_threads =
        threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
    n_threads = std::clamp(n_threads, 1, std::max(1, n_cameras));
    std::vector<std::unique_ptr<DetectWorker>> workers;
    for (int t = 0; t < n_threads; ++t) {
      auto w = std::make_unique<DetectWorker>();
      if (!objects.empty()) {
        w->identifier = std::make_unique<TargetIdentifier>(objects, IdentifyOptions(),
                                                           object_files);
      }
      workers.push_back(std::move(w));
    }

    DetectionsWriter writer(out_path);
    std::unique_ptr<CsvWriter> rejected;
    if (!rejected_path.empty()) {
      rejected = std::make_unique<CsvWriter>(
          rejected_path,
          std::vector<std::string>{"camera", "frame", "u", "v", "reason", "area_px",
                                   "major_px", "minor_px", "peak"});
    }
    // The first image of a camera fixes its size when no network gives it.
    std::vector<int> expected_width(n_cameras, 0), expected_height(n_cameras, 0);
    for (int c = 0; c < n_cameras; ++c) {
      auto it = cameras_by_id.find(dataset.cameras[c]);
      if (it != cameras_by_id.end()) {
        expected_width[c] = it->second->camera.width;
        expected_height[c] = it->second->camera.height;
      }
    }

    ProgressPrinter progress("detect", quiet);
    const auto start = std::chrono::steady_clock::now();
    long long n_images = 0, n_blobs = 0, n_named = 0, n_missing = 0, n_failed = 0;
    std::vector<ImageResult> results(n_cameras);
    for (size_t fi = 0; fi < dataset.frames.size(); ++fi) {
      const int frame = dataset.frames[fi].frame;
      auto work = [&](int t) {
        DetectWorker& w = *workers[t];
        for (int c = t; c < n_cameras; c += n_threads) {
          ImageResult& r = results[c];
          r = ImageResult();
          const std::string path = dataset.ImagePath(dataset.cameras[c], frame);
          std::error_code ec;
          if (!std::filesystem::exists(path, ec)) continue;  // no picture: not an error
          r.present = true;
          try {
            ReadImage(path, &w.image);
          } catch (const std::exception& e) {
            r.error = e.what();
            continue;
          }
          r.width = w.image.width;
          r.height = w.image.height;
          if (expected_width[c] > 0 && (w.image.width != expected_width[c] ||
                                        w.image.height != expected_height[c])) {
            r.error = path + ": image is " + std::to_string(w.image.width) + "x" +
                      std::to_string(w.image.height) + ", camera " +
                      dataset.cameras[c] + " is " + std::to_string(expected_width[c]) +
                      "x" + std::to_string(expected_height[c]);
            continue;
          }
          DetectBlobs(w.image, options, &w.workspace, &r.blobs);
          if (w.identifier) {
            // Accepted blobs are named; merged ones may be split into the
            // targets they hold (appended to r.blobs, Blob::deblended).
            auto it = cameras_by_id.find(dataset.cameras[c]);
            const Camera* camera =
                it != cameras_by_id.end() ? &it->second->camera : nullptr;
            r.names = w.identifier->Identify(w.image, &r.blobs, camera);
          }
        }
      };
      std::vector<std::thread> pool;
      for (int t = 1; t < n_threads; ++t) pool.emplace_back(work, t);
      work(0);
      for (auto& th : pool) th.join();

      for (int c = 0; c < n_cameras; ++c) {
        ImageResult& r = results[c];
        if (!r.present) {
          ++n_missing;
          continue;
        }
        if (!r.error.empty()) {
          // Reported and skipped; the rest of the dataset is processed.
          std::fprintf(stderr, "retrotrack detect: frame %d, camera %s: %s\n", frame,
                       dataset.cameras[c].c_str(), r.error.c_str());
          ++n_failed;
          continue;
        }
        if (expected_width[c] == 0) {
          expected_width[c] = r.width;
          expected_height[c] = r.height;
        }
        ++n_images;
        for (size_t i = 0; i < r.blobs.size(); ++i) {
          const Blob& b = r.blobs[i];
          if (b.reject != RejectReason::kNone) {
            if (!rejected) continue;
            rejected->WriteRow({dataset.cameras[c], std::to_string(frame),
                                FormatFixed(b.u, 4), FormatFixed(b.v, 4),
                                RejectReasonName(b.reject), std::to_string(b.area_px),
                                FormatFixed(b.major_px, 2), FormatFixed(b.minor_px, 2),
                                FormatFixed(b.peak, 0)});
            continue;
          }
          Detection d;
          d.camera = dataset.cameras[c];
          d.frame = frame;
          d.u = b.u;
          d.v = b.v;
          d.name = r.names.empty() ? "" : r.names[i];
          d.diameter_px = b.diameter_px;
          d.peak = b.peak;
          d.quality = b.quality;
          d.sigma_px = b.sigma_px;
          d.major_px = b.major_px;
          d.minor_px = b.minor_px;
          d.angle_deg = b.angle_deg;
          d.deblended = b.deblended;
          writer.Write(d);
          ++n_blobs;
          if (!d.name.empty()) ++n_named;
        }
      }
      progress.Update(
          static_cast<int>(fi + 1), static_cast<int>(dataset.frames.size()),
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
              .count());
    }
    writer.Close();
    if (rejected) rejected->Close();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf(
        "wrote %s: %lld images (%lld missing, %lld unreadable), %lld targets, %lld "
        "named, "
        "%.1f s (%.1f images/s)\n",
        out_path.c_str(), n_images, n_missing, n_failed, n_blobs, n_named, seconds,
        seconds > 0 ? n_images / seconds : 0.0);
    if (n_failed > 0) {
      std::fprintf(stderr,
                   "retrotrack detect: %lld image(s) could not be read; see above\n",
                   n_failed);
      return kExitFailure;
    }
    return kExitOk;
  });
}

}  // namespace retrotrack
