// The frame pipeline: a dataset's frames streamed in order, each camera's
// image read, its blobs detected and, given objects, named, on the global
// thread pool (modules/core/thread_pool.h). `retrotrack detect` runs on it;
// tracking, calibration and `retrotrack run` will.
//
// Frames go in batches of a few (enough to keep every core busy): first
// every image of the batch is read and detected in parallel, then each
// camera's images are named in frame order by that camera's own
// TargetIdentifier (without intrinsics it learns the camera's focal length
// from image to image, so the names do not depend on the thread count).
// Nothing is kept once the sink has seen a frame: memory holds one batch.
//
// Usage:
//   FramePipeline pipeline(dataset, objects, object_files, &network, options);
//   pipeline.Run([&](const FrameResult& frame) { write its rows },
//                [&](int done, int total) { progress });
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "modules/core/dataset.h"
#include "modules/core/detections.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/detect/detect.h"
#include "modules/naming/identify.h"

namespace retrotrack {

struct PipelineOptions {
  DetectOptions detect;
  IdentifyOptions identify;
  // Frames per batch; 0: enough that every thread has an image to work on.
  int batch_frames = 0;
  // A given network may lack cameras of the dataset: those are named
  // without intrinsics, as without a network (recalibration with new nodes).
  bool network_may_lack_cameras = false;

  void Check() const;
};

// One camera's image of a frame.
struct CameraImage {
  enum class Status { kMissing, kFailed, kOk };
  Status status = Status::kMissing;  // kMissing: no file (not an error)
  std::string error;                 // kFailed: why, naming the file
  int width = 0, height = 0;
  // Accepted blobs, the rejected ones when DetectOptions::keep_rejected (or
  // naming, which splits merged ones), and the targets naming measured
  // from merged blobs (Blob::deblended).
  std::vector<Blob> blobs;
  std::vector<std::string> names;  // aligned with blobs; empty without objects
  IdentifyStats stats;             // of naming
};

struct FrameResult {
  const FrameInfo* frame = nullptr;  // the dataset's
  std::vector<CameraImage> images;   // in the dataset's camera order
};

// A frame's accepted (and deblended) blobs with their names as the rows of a
// detections log (spec section 6, RoundAsLogged), per camera, in the dataset's
// camera order: what `detect` writes and what tracking reads, from images or
// from a node's log alike.
void ToDetections(const FrameResult& frame, const std::vector<std::string>& cameras,
                  std::vector<CameraDetections>* out);

class FramePipeline {
 public:
  // network may be nullptr (naming then estimates each camera's pinhole);
  // given, it must hold every camera of the dataset (InputError naming the
  // camera otherwise, unless options.network_may_lack_cameras), and images
  // must have its sizes. Without a network
  // the first image of a camera fixes its size. object_sources name the
  // objects' files in errors.
  FramePipeline(const Dataset& dataset, const std::vector<ObjectModel>& objects,
                const std::vector<std::string>& object_sources, const Network* network,
                const PipelineOptions& options);
  ~FramePipeline();

  // Runs every frame; sink sees them in frame order, on the calling thread.
  // progress(frames done, frames) after each frame, if given. An exception
  // of the sink or a stage stops the run and is rethrown.
  void Run(const std::function<void(const FrameResult&)>& sink,
           const std::function<void(int, int)>& progress = nullptr);

 private:
  struct Slot;
  void ReadAndDetect(int frame, int camera, Slot* slot, CameraImage* out, Image* image);
  // "PATH: image is WxH, camera C is WxH".
  std::string SizeError(int frame, int camera, int width, int height) const;
  void NameImages(int camera, std::vector<FrameResult>* batch,
                  std::vector<Image>* images);

  const Dataset& dataset_;
  PipelineOptions options_;
  std::vector<const Camera*> cameras_;  // by dataset camera; nullptr without network
  std::vector<int> width_, height_;     // expected image sizes, 0: not yet known
  std::vector<std::unique_ptr<TargetIdentifier>> identifiers_;  // by camera
  std::vector<std::unique_ptr<Slot>> slots_;                    // by pool slot
};

}  // namespace retrotrack
