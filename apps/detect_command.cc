// retrotrack detect DATASET --out detections.csv [--object FILE]... [--network FILE]
//
// Flags in, the frame pipeline (modules/pipeline) over the dataset, the
// detections log (and the rejected blobs) out, frame by frame.
#include <chrono>
#include <cstdio>
#include <memory>

#include "apps/command.h"
#include "apps/commands.h"
#include "modules/core/csv.h"
#include "modules/core/dataset.h"
#include "modules/core/detections.h"
#include "modules/core/errors.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/thread_pool.h"
#include "modules/pipeline/frame_pipeline.h"
#include "modules/track/track_sequence.h"

namespace retrotrack {

namespace {

// Counts of the summary line.
struct DetectTally {
  long long images = 0, blobs = 0, named = 0, missing = 0, failed = 0;
  std::vector<std::string> missing_images;  // the first kMaxListedMissing
};

// The rows of one frame: accepted (and deblended) blobs to the log, rejected
// ones to `rejected` if given; unreadable images reported on stderr.
void WriteFrame(const Dataset& dataset, const FrameResult& result,
                DetectionsWriter* writer, CsvWriter* rejected, DetectTally* tally,
                std::vector<CameraDetections>* rows) {
  const int frame = result.frame->frame;
  ToDetections(result, dataset.cameras, rows);
  for (size_t c = 0; c < result.images.size(); ++c) {
    const CameraImage& r = result.images[c];
    const std::string& camera = dataset.cameras[c];
    if (r.status == CameraImage::Status::kMissing) {
      if (tally->missing_images.size() < kMaxListedMissing) {
        tally->missing_images.push_back(dataset.ImagePath(camera, frame));
      }
      ++tally->missing;
      continue;
    }
    if (r.status == CameraImage::Status::kFailed) {
      // Reported and skipped; the rest of the dataset is processed.
      std::fprintf(stderr, "retrotrack detect: frame %d, camera %s: %s\n", frame,
                   camera.c_str(), OneLine(r.error).c_str());
      ++tally->failed;
      continue;
    }
    ++tally->images;
    if (rejected != nullptr) {
      for (const Blob& b : r.blobs) {
        if (b.reject == RejectReason::kNone) continue;
        rejected->WriteRow({camera, std::to_string(frame), FormatFixed(b.u, 4),
                            FormatFixed(b.v, 4), RejectReasonName(b.reject),
                            std::to_string(b.area_px), FormatFixed(b.major_px, 2),
                            FormatFixed(b.minor_px, 2), FormatFixed(b.peak, 0)});
      }
    }
    for (const Detection& d : (*rows)[c].blobs) {
      writer->Write(d);
      ++tally->blobs;
      if (!d.name.empty()) ++tally->named;
    }
  }
}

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
  AddQuietFlag(app, &quiet);

  SetHelpFooter(
      app,
      {"retrotrack detect cell --object calib/cube.json --object calib/artefact.json "
       "\\\n      --network cell/network_truth.json --out cell/detections.csv",
       "retrotrack detect cell --out cell/blobs.csv --rejected cell/rejected.csv"});

  return RunCommand(app, argc, argv, [&]() {
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    SetGlobalThreadCount(threads);
    PipelineOptions pipeline;
    pipeline.detect = options;
    pipeline.detect.keep_rejected = !rejected_path.empty();
    const Dataset dataset = ReadDataset(dataset_path);
    std::vector<ObjectModel> objects;
    for (const std::string& f : object_files) objects.push_back(ReadObjectFile(f));
    Network network;
    if (!network_path.empty()) {
      network = ReadNetworkFile(network_path);
      for (const std::string& id : dataset.cameras) {
        if (network.FindCamera(id) < 0) {
          throw InputError(network_path + ": camera '" + id +
                           "' of the dataset is missing");
        }
      }
    }
    if (!objects.empty() && network_path.empty() && !quiet) {
      std::fprintf(
          stderr,
          "retrotrack detect: naming without --network: each camera's pinhole is "
          "estimated from its images, its distortion ignored; 0.3-1.6%% fewer "
          "targets are named\n");
    }
    FramePipeline frames(dataset, objects, object_files,
                         network_path.empty() ? nullptr : &network, pipeline);
    CreateParent(out_path);
    if (!rejected_path.empty()) CreateParent(rejected_path);
    DetectionsWriter writer(out_path);
    std::unique_ptr<CsvWriter> rejected;
    if (!rejected_path.empty()) {
      rejected = std::make_unique<CsvWriter>(
          rejected_path,
          std::vector<std::string>{"camera", "frame", "u", "v", "reason", "area_px",
                                   "major_px", "minor_px", "peak"});
    }
    ProgressPrinter progress("detect", quiet);
    const auto start = std::chrono::steady_clock::now();
    auto elapsed_s = [&]() {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
    };
    DetectTally tally;
    std::vector<CameraDetections> rows;
    frames.Run(
        [&](const FrameResult& frame) {
          WriteFrame(dataset, frame, &writer, rejected.get(), &tally, &rows);
        },
        [&](int done, int total) { progress.Update(done, total, elapsed_s()); });
    writer.Close();
    if (rejected) rejected->Close();
    WarnMissingImages("retrotrack detect", tally.missing, tally.missing_images);
    const double seconds = elapsed_s();
    Summary(
        "wrote %s: %lld images (%lld missing, %lld unreadable), %lld targets, %lld "
        "named, %.1f s (%.1f images/s)\n",
        out_path.c_str(), tally.images, tally.missing, tally.failed, tally.blobs,
        tally.named, seconds, seconds > 0 ? tally.images / seconds : 0.0);
    if (tally.failed > 0) {
      std::fprintf(stderr,
                   "retrotrack detect: %lld image(s) could not be used (unreadable or "
                   "wrongly sized); see above\n",
                   tally.failed);
      return kExitFailure;
    }
    return kExitOk;
  });
}

}  // namespace retrotrack
