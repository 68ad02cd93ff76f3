// Tracking a whole dataset: frames streamed in order, from the images (the
// frame pipeline: read, detect, name) or from detections logs made at the
// nodes, each frame tracked (frame_tracker.h), and the pose log's rows (spec
// section 7) handed to a sink in frame order: one row per frame and object,
// then the relative rows asked for. `retrotrack track` and `retrotrack run`
// run on it.
//
// Memory holds a batch of frames (and, from logs with the dataset streamed,
// nothing that grows with their number). From logs, frames are tracked in parallel
// on the global thread pool (one tracker per slot); from images, detection
// runs in parallel and tracking on the calling thread. A frame's rows do not
// depend on the other frames, so a range (first_frame, last_frame) gives the
// rows of the whole run for those frames.
//
// Usage:
//   TrackSequenceOptions options;
//   TrackSequence sequence(dataset, objects, object_files, network, options);
//   TrackTally tally = sequence.RunImages(sink, progress);
//   // or sequence.RunDetections({"det.csv"}, sink, progress)
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "modules/core/dataset.h"
#include "modules/core/frame_set.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/pose_log.h"
#include "modules/pipeline/frame_pipeline.h"
#include "modules/track/frame_tracker.h"

namespace retrotrack {

struct TrackSequenceOptions {
  PipelineOptions pipeline;  // the image path
  TrackOptions track;
  // Frames tracked: the dataset's frames with first_frame <= frame <= last_frame.
  int first_frame = 0;
  int last_frame = std::numeric_limits<int>::max();
  // Relative rows TOOL@REFERENCE (T_REFERENCE_TOOL), by object name.
  std::vector<std::pair<std::string, std::string>> relative;
  // Frames per batch of the log path.
  int batch_frames = 64;

  void Check() const;
};

// What one camera gave a run.
struct CameraTally {
  long long images = 0, missing = 0, failed = 0;
  long long detections = 0;    // blobs in its images
  long long observations = 0;  // its target images in the final fits of ok poses
  double sum_sq_px = 0.0;      // their squared reprojection residuals

  double rms_px() const;  // NaN without observations
};

// Missing images a tally lists by path (the rest are counted).
constexpr size_t kMaxListedMissing = 5;

// What a run saw, for its summary and exit code.
struct TrackTally {
  int frames = 0;
  long long images = 0, missing = 0, failed = 0;
  long long names_added = 0, names_dropped = 0;
  long long unknown_camera_rows = 0;  // log path: rows of cameras not in the dataset
  std::vector<std::string> unknown_cameras;
  std::vector<int> log_frames_not_in_dataset;  // log path, at most 10 listed
  std::map<std::string, std::map<std::string, int>> status;  // object -> word -> rows
  std::vector<CameraTally> cameras;  // in the dataset's camera order
  // Unreadable or wrongly sized images: "frame F, camera C: why" (the first
  // 20; `failed` counts them all).
  std::vector<std::string> failures;
  // Images that are not there (images path): their paths, the first
  // kMaxListedMissing; `missing` counts them all.
  std::vector<std::string> missing_images;
};

class TrackSequence {
 public:
  // Objects named in options.relative must be among objects (InputError).
  TrackSequence(const Dataset& dataset, const std::vector<ObjectModel>& objects,
                const std::vector<std::string>& object_sources, const Network& network,
                const TrackSequenceOptions& options);

  using Sink =
      std::function<void(const FrameInfo& frame, const std::vector<PoseRecord>& rows)>;
  using Progress = std::function<void(int done, int total)>;
  // Called for each image that could not be used, as it is found.
  using Warn = std::function<void(const std::string& message)>;

  // Frames read from the dataset's file (dataset.file) as they are tracked
  // rather than taken from dataset.frames, which is then empty (the dataset
  // read with ReadDatasetHeader): memory then does not grow with the number
  // of frames. `frames`: the numbers of the file's frames, as
  // ReadDatasetHeader's on_frame saw them.
  void StreamFramesFromFile(FrameSet frames);

  TrackTally RunImages(const Sink& sink, const Progress& progress = nullptr,
                       const Warn& warn = nullptr);
  TrackTally RunDetections(const std::vector<std::string>& logs, const Sink& sink,
                           const Progress& progress = nullptr,
                           const Warn& warn = nullptr);

 private:
  // The rows of one tracked frame.
  void Rows(const FrameInfo& frame, const FrameTrack& track,
            std::vector<PoseRecord>* rows) const;
  void Count(const std::vector<CameraDetections>& images, const FrameTrack& track,
             const std::vector<PoseRecord>& rows, TrackTally* tally) const;

  const Dataset& dataset_;
  std::vector<ObjectModel> objects_;
  std::vector<std::string> object_sources_;
  const Network& network_;
  TrackSequenceOptions options_;
  // The dataset's frames: dataset_.frames[first_, end_) are in range, or,
  // streamed, those of dataset_.file in range.
  FrameSet dataset_frames_;
  bool stream_ = false;
  size_t first_ = 0, end_ = 0;
  std::vector<std::pair<int, int>> relative_;  // (tool, reference) object indices

  // The frames in range, in order, from either source.
  class Frames;
};

}  // namespace retrotrack
