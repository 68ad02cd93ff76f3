// retrotrack track DATASET --network FILE --object FILE... --out poses.csv
//                  [--detections LOG]... [--frames FIRST:LAST]
//                  [--relative TOOL:REFERENCE]... [--tum DIR]
//
// Flags in, the tracked sequence (modules/track) over the dataset's images or
// the nodes' detections logs, the pose log (spec section 7) and TUM files
// (section 11) out, frame by frame.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include "apps/command.h"
#include "apps/commands.h"
#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/frame_set.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/pose_log.h"
#include "modules/core/thread_pool.h"
#include "modules/core/tum.h"
#include "modules/track/track_sequence.h"

namespace retrotrack {

namespace {

// "FIRST:LAST", "FIRST:" or ":LAST" (inclusive frame numbers).
void ParseFrameRange(const std::string& text, int* first, int* last) {
  const size_t colon = text.find(':');
  if (colon == std::string::npos) {
    throw UsageError("--frames " + text +
                     ": expected FIRST:LAST (either may be empty)");
  }
  const auto number = [&](const std::string& part, int fallback) {
    if (part.empty()) return fallback;
    size_t used = 0;
    long long v = -1;
    try {
      v = std::stoll(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != part.size() || v < 0 || v > std::numeric_limits<int>::max()) {
      throw UsageError("--frames " + text + ": '" + part + "' is not a frame number");
    }
    return static_cast<int>(v);
  };
  *first = number(text.substr(0, colon), 0);
  *last = number(text.substr(colon + 1), std::numeric_limits<int>::max());
  if (*last < *first) throw UsageError("--frames " + text + ": LAST is before FIRST");
}

// "cube 998 ok, 2 lost; artefact 1000 ok"
std::string StatusSummary(const TrackTally& tally) {
  std::string text;
  for (const auto& [object, words] : tally.status) {
    if (!text.empty()) text += "; ";
    text += object;
    auto ok = words.find("ok");
    text += " " + std::to_string(ok == words.end() ? 0 : ok->second) + " ok";
    for (const auto& [word, count] : words) {
      if (word != "ok") text += ", " + std::to_string(count) + " " + word;
    }
  }
  return text;
}

}  // namespace

int RunTrack(int argc, char** argv) {
  CLI::App app(
      "Track every object in every frame: its 6-DoF pose from all cameras, a pose log",
      "retrotrack track");
  std::string dataset_path, network_path, out_path, frames_text, tum_dir;
  std::vector<std::string> object_files, detection_logs, relative;
  int threads = 0;
  bool quiet = false;
  DetectOptions detect;
  TrackOptions track;
  bool sigmas_as_given = false;
  app.add_option("DATASET", dataset_path, "dataset folder (or its dataset.json)")
      ->required();
  app.add_option("--network", network_path, "camera network (spec section 3)")
      ->required();
  app.add_option("--object", object_files, "object files of the objects to track")
      ->required();
  app.add_option("--out", out_path, "pose log to write (CSV, spec section 7)")
      ->required();
  app.add_option("--detections", detection_logs,
                 "track from detections logs made at the nodes (`retrotrack detect "
                 "--object ...`) instead of the images; repeat for one log per node");
  app.add_option("--frames", frames_text,
                 "track frames FIRST:LAST only (inclusive; either end may be empty)");
  app.add_option("--relative", relative,
                 "also write TOOL@REFERENCE rows: the tool's pose in the reference "
                 "object's frame (repeatable)");
  app.add_option(
      "--tum", tum_dir,
      "also write one TUM trajectory per object (and relative pair) into DIR");
  app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_option("--threshold-sigma", detect.threshold_sigma,
                 "detection threshold above background (noise sigmas)")
      ->capture_default_str();
  app.add_option("--gain", detect.gain_e_per_dn,
                 "conversion gain e-/DN for the centre's sigma (0: read noise only)")
      ->capture_default_str();
  app.add_option("--sigma-floor", track.sigma_floor_px,
                 "floor of a centre's 1-sigma (px), in quadrature with the detector's: "
                 "the centre model's own error")
      ->capture_default_str();
  app.add_flag("--sigmas-as-given", sigmas_as_given,
               "take the centres' sigmas as true: do not scale the covariance by the "
               "fit's robust residual scale");
  AddQuietFlag(app, &quiet);

  SetHelpFooter(app,
                {"retrotrack track cell --network cell/network_truth.json --object "
                 "calib/cube.json \\\n      --object calib/artefact.json --relative "
                 "artefact:cube --out cell/poses.csv",
                 "retrotrack track cell --detections cell/detections.csv --network "
                 "cell/network_truth.json \\\n      --object calib/cube.json --object "
                 "calib/artefact.json --frames 0:99 --out part.csv"});

  return RunCommand(app, argc, argv, [&]() {
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    TrackSequenceOptions options;
    options.pipeline.detect = detect;
    options.track = track;
    options.track.scale_covariance_by_residuals = !sigmas_as_given;
    if (!frames_text.empty()) {
      ParseFrameRange(frames_text, &options.first_frame, &options.last_frame);
    }
    for (const std::string& pair : relative) {
      const size_t colon = pair.find(':');
      if (colon == std::string::npos || colon == 0 || colon + 1 == pair.size()) {
        throw UsageError("--relative " + pair + ": expected TOOL:REFERENCE");
      }
      options.relative.push_back({pair.substr(0, colon), pair.substr(colon + 1)});
    }
    SetGlobalThreadCount(threads);
    // From logs the frames are streamed from dataset.json as they are
    // tracked, so that a long run's memory stays flat; images need the list.
    FrameSet frame_numbers;
    const Dataset dataset =
        detection_logs.empty()
            ? ReadDataset(dataset_path)
            : ReadDatasetHeader(dataset_path, [&](const FrameInfo& f) {
                frame_numbers.Add(f.frame);
              });
    const Network network = ReadNetworkFile(network_path);
    for (const std::string& id : dataset.cameras) {
      if (network.FindCamera(id) < 0) {
        throw InputError(network_path + ": camera '" + id +
                         "' of the dataset is missing");
      }
    }
    std::vector<ObjectModel> objects;
    for (const std::string& f : object_files) objects.push_back(ReadObjectFile(f));
    TrackSequence sequence(dataset, objects, object_files, network, options);
    if (!detection_logs.empty())
      sequence.StreamFramesFromFile(std::move(frame_numbers));

    CreateParent(out_path);
    PoseLogWriter writer(out_path);
    std::map<std::string, std::unique_ptr<TumWriter>> tum;
    CreateFolder(tum_dir);
    const auto write = [&](const FrameInfo&, const std::vector<PoseRecord>& rows) {
      for (const PoseRecord& r : rows) {
        writer.Write(r);
        if (tum_dir.empty()) continue;
        auto& file = tum[r.object];
        if (!file) {
          file = std::make_unique<TumWriter>(
              (std::filesystem::path(tum_dir) / (r.object + ".tum")).string(),
              r.object);
        }
        if (r.ok()) file->Write(r.time, r.T_world_object);
      }
    };
    ProgressPrinter progress("track", quiet);
    const auto start = std::chrono::steady_clock::now();
    auto elapsed_s = [&]() {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
    };
    const auto on_progress = [&](int done, int total) {
      progress.Update(done, total, elapsed_s());
    };
    const auto warn = [&](const std::string& message) {
      std::fprintf(stderr, "retrotrack track: %s\n", OneLine(message).c_str());
    };
    const TrackTally tally =
        detection_logs.empty()
            ? sequence.RunImages(write, on_progress, warn)
            : sequence.RunDetections(detection_logs, write, on_progress, warn);
    writer.Close();
    for (auto& [name, file] : tum) file->Close();
    if (!tally.log_frames_not_in_dataset.empty()) {
      std::string list;
      for (int f : tally.log_frames_not_in_dataset) {
        list += (list.empty() ? "" : ", ") + std::to_string(f);
      }
      warn("the detections logs hold frames the dataset does not have (" + list +
           (tally.log_frames_not_in_dataset.size() >= 10 ? ", ..." : "") +
           "): skipped");
    }
    if (detection_logs.empty()) {
      WarnMissingImages("retrotrack track", tally.missing, tally.missing_images);
    }
    const double seconds = elapsed_s();
    Summary(
        "wrote %s: %d frames, %lld images (%lld missing, %lld unusable); %s; %lld "
        "target images named across cameras, %lld names dropped; %.1f s (%.1f "
        "frames/s)\n",
        out_path.c_str(), tally.frames, tally.images, tally.missing, tally.failed,
        StatusSummary(tally).c_str(), tally.names_added, tally.names_dropped, seconds,
        seconds > 0 ? tally.frames / seconds : 0.0);
    if (tally.failed > 0) {
      std::fprintf(stderr,
                   "retrotrack track: %lld image(s) could not be used (unreadable or "
                   "wrongly sized); see above\n",
                   tally.failed);
      return kExitFailure;
    }
    return kExitOk;
  });
}

}  // namespace retrotrack
