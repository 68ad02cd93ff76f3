#include "modules/track/track_sequence.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/core/interrupt.h"
#include "modules/core/thread_pool.h"

namespace retrotrack {

namespace {

constexpr size_t kMaxListedFailures = 20;
constexpr size_t kMaxListedFrames = 10;

PoseRecord RecordOf(const FrameInfo& frame, const std::string& object,
                    const TrackedObject& t) {
  PoseRecord r;
  r.frame = frame.frame;
  r.time = frame.time;
  r.object = object;
  r.status = StatusName(t.status);
  r.tags = frame.tags;
  r.targets = t.targets;
  r.cameras = t.cameras;
  if (t.ok()) {
    r.T_world_object = t.T_world_object;
    r.rms_px = t.rms_px;
    r.sigma_t_mm = t.sigma_t_mm;
    r.sigma_r_deg = t.sigma_r_deg;
  }
  return r;
}

}  // namespace

void TrackSequenceOptions::Check() const {
  pipeline.Check();
  track.Check();
  CHECK_OPTION("TrackSequenceOptions", last_frame, last_frame >= first_frame);
  CHECK_OPTION("TrackSequenceOptions", batch_frames, batch_frames >= 1);
}

TrackSequence::TrackSequence(const Dataset& dataset,
                             const std::vector<ObjectModel>& objects,
                             const std::vector<std::string>& object_sources,
                             const Network& network,
                             const TrackSequenceOptions& options)
    : dataset_(dataset),
      objects_(objects),
      object_sources_(object_sources),
      network_(network),
      options_(options) {
  options_.Check();
  for (const std::string& id : dataset.cameras) {
    if (network.FindCamera(id) < 0) {
      throw InputError("network: camera '" + id + "' of the dataset is missing");
    }
  }
  // Frames are strictly increasing (the dataset reader checks it): the
  // range is a slice.
  const auto& frames = dataset.frames;
  const auto before = [](const FrameInfo& f, int n) { return f.frame < n; };
  first_ = static_cast<size_t>(
      std::lower_bound(frames.begin(), frames.end(), options_.first_frame, before) -
      frames.begin());
  end_ = first_;
  while (end_ < frames.size() && frames[end_].frame <= options_.last_frame) ++end_;
  for (const FrameInfo& f : frames) dataset_frames_.Add(f.frame);
  const auto find = [&](const std::string& name) {
    for (size_t o = 0; o < objects_.size(); ++o) {
      if (objects_[o].name == name) return static_cast<int>(o);
    }
    throw InputError("relative pose: no object named '" + name + "' among the objects");
  };
  for (const auto& [tool, reference] : options_.relative) {
    relative_.push_back({find(tool), find(reference)});
  }
}

void TrackSequence::Rows(const FrameInfo& frame, const FrameTrack& track,
                         std::vector<PoseRecord>* rows) const {
  rows->clear();
  for (size_t o = 0; o < objects_.size(); ++o) {
    rows->push_back(RecordOf(frame, objects_[o].name, track.objects[o]));
  }
  for (const auto& [tool, reference] : relative_) {
    const TrackedObject& a = track.objects[tool];
    const TrackedObject& b = track.objects[reference];
    TrackedObject rel;
    rel.status = !a.ok() ? a.status : b.status;
    rel.targets = a.targets + b.targets;
    rel.cameras = 0;
    if (a.ok() && b.ok()) {
      RelativePose(a.T_world_object, a.covariance, b.T_world_object, b.covariance,
                   &rel.T_world_object, &rel.covariance);
      PoseSigmas(rel.T_world_object, rel.covariance, &rel.sigma_t_mm, &rel.sigma_r_deg);
      rel.rms_px = std::sqrt((a.rms_px * a.rms_px * a.observations +
                              b.rms_px * b.rms_px * b.observations) /
                             std::max(1, a.observations + b.observations));
      rel.cameras = std::max(a.cameras, b.cameras);
    }
    rows->push_back(
        RecordOf(frame, objects_[tool].name + "@" + objects_[reference].name, rel));
  }
}

void TrackSequence::Count(const std::vector<CameraDetections>& images,
                          const FrameTrack& track, const std::vector<PoseRecord>& rows,
                          TrackTally* tally) const {
  ++tally->frames;
  tally->cameras.resize(images.size());
  for (size_t c = 0; c < images.size(); ++c) {
    const CameraDetections& image = images[c];
    CameraTally& camera = tally->cameras[c];
    switch (image.status) {
      case CameraDetections::Status::kOk:
        ++tally->images;
        ++camera.images;
        camera.detections += static_cast<long long>(image.blobs.size());
        break;
      case CameraDetections::Status::kMissing:
        ++tally->missing;
        ++camera.missing;
        break;
      case CameraDetections::Status::kFailed:
        ++tally->failed;
        ++camera.failed;
        break;
    }
  }
  for (const TrackedObject& t : track.objects) {
    tally->names_added += t.names_added;
    tally->names_dropped += t.names_dropped;
    if (!t.ok()) continue;
    for (size_t c = 0; c < t.camera_observations.size() && c < images.size(); ++c) {
      tally->cameras[c].observations += t.camera_observations[c];
      tally->cameras[c].sum_sq_px += t.camera_sum_sq_px[c];
    }
  }
  for (const PoseRecord& r : rows) ++tally->status[r.object][r.status];
}

double CameraTally::rms_px() const {
  return observations > 0 ? std::sqrt(sum_sq_px / static_cast<double>(observations))
                          : std::numeric_limits<double>::quiet_NaN();
}

void TrackSequence::StreamFramesFromFile(FrameSet frames) {
  if (dataset_.file.empty()) {
    throw InputError("streamed frames: the dataset has no file to read them from");
  }
  dataset_frames_ = std::move(frames);
  stream_ = true;
}

// The frames in range in order: a slice of dataset.frames, or the file's
// frames read one at a time.
class TrackSequence::Frames {
 public:
  explicit Frames(const TrackSequence& s) : s_(s), next_(s.first_) {
    if (s.stream_) file_ = std::make_unique<DatasetFrameReader>(s.dataset_.file);
  }
  int total() const {
    return s_.stream_ ? static_cast<int>(s_.dataset_frames_.CountIn(
                            s_.options_.first_frame, s_.options_.last_frame))
                      : static_cast<int>(s_.end_ - s_.first_);
  }
  // The next frame in range into *frame; false after the last.
  bool Next(FrameInfo* frame) {
    if (!s_.stream_) {
      if (next_ >= s_.end_) return false;
      *frame = s_.dataset_.frames[next_++];
      return true;
    }
    while (file_->Next(frame)) {
      if (frame->frame < s_.options_.first_frame) continue;
      if (frame->frame > s_.options_.last_frame) break;
      return true;
    }
    return false;
  }

 private:
  const TrackSequence& s_;
  size_t next_;
  std::unique_ptr<DatasetFrameReader> file_;
};

TrackTally TrackSequence::RunImages(const Sink& sink, const Progress& progress,
                                    const Warn& warn) {
  Dataset range = dataset_;
  range.frames.clear();
  {
    Frames frames(*this);
    FrameInfo f;
    while (frames.Next(&f)) range.frames.push_back(f);
  }
  FramePipeline pipeline(range, objects_, object_sources_, &network_,
                         options_.pipeline);
  FrameTracker tracker(objects_, network_, dataset_.cameras, options_.track);
  TrackTally tally;
  std::vector<CameraDetections> images;
  FrameTrack track;
  std::vector<PoseRecord> rows;
  pipeline.Run(
      [&](const FrameResult& frame) {
        for (size_t c = 0; c < frame.images.size(); ++c) {
          const CameraImage& image = frame.images[c];
          if (image.status == CameraImage::Status::kMissing &&
              tally.missing_images.size() < kMaxListedMissing) {
            tally.missing_images.push_back(
                dataset_.ImagePath(dataset_.cameras[c], frame.frame->frame));
          }
          if (image.status != CameraImage::Status::kFailed) continue;
          const std::string message = "frame " + std::to_string(frame.frame->frame) +
                                      ", camera " + dataset_.cameras[c] + ": " +
                                      image.error;
          if (tally.failures.size() < kMaxListedFailures)
            tally.failures.push_back(message);
          if (warn) warn(message);
        }
        ToDetections(frame, dataset_.cameras, &images);
        tracker.Track(images, &track);
        Rows(*frame.frame, track, &rows);
        Count(images, track, rows, &tally);
        sink(*frame.frame, rows);
      },
      progress);
  return tally;
}

TrackTally TrackSequence::RunDetections(const std::vector<std::string>& logs,
                                        const Sink& sink, const Progress& progress,
                                        const Warn& warn) {
  DetectionsFrameReader reader(logs, dataset_.cameras);
  TrackTally tally;
  // Frames in the logs that the dataset does not have: a log of another
  // dataset, or of a longer run. Said once, not tracked.
  tally.log_frames_not_in_dataset =
      reader.frames().FirstNotIn(dataset_frames_, kMaxListedFrames);
  ThreadPool& pool = GlobalThreadPool();
  std::vector<std::unique_ptr<FrameTracker>> trackers;
  for (int s = 0; s < pool.num_threads(); ++s) {
    trackers.push_back(std::make_unique<FrameTracker>(
        objects_, network_, dataset_.cameras, options_.track));
  }
  const int batch = options_.batch_frames;
  std::vector<std::vector<CameraDetections>> images(batch);
  std::vector<FrameTrack> tracks(batch);
  std::vector<std::vector<PoseRecord>> rows(batch);
  std::vector<FrameInfo> infos(batch);
  Frames frames(*this);
  const int total = frames.total();
  int done = 0;
  while (true) {
    ThrowIfInterrupted();
    int n = 0;
    while (n < batch && frames.Next(&infos[n])) ++n;
    if (n == 0) break;
    for (int i = 0; i < n; ++i) reader.Read(infos[i].frame, &images[i]);
    pool.ParallelFor(n, [&](int i, int slot) {
      trackers[slot]->Track(images[i], &tracks[i]);
      Rows(infos[i], tracks[i], &rows[i]);
    });
    for (int i = 0; i < n; ++i) {
      Count(images[i], tracks[i], rows[i], &tally);
      sink(infos[i], rows[i]);
      if (progress) progress(++done, total);
    }
  }
  tally.unknown_camera_rows = reader.unknown_camera_rows();
  tally.unknown_cameras = reader.unknown_cameras();
  if (warn && !tally.unknown_cameras.empty()) {
    std::string list;
    for (const std::string& c : tally.unknown_cameras)
      list += (list.empty() ? "" : ", ") + c;
    warn(std::to_string(tally.unknown_camera_rows) +
         " detections of cameras not in the dataset skipped (" + list + ")");
  }
  return tally;
}

}  // namespace retrotrack
