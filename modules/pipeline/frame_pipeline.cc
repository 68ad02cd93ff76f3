#include "modules/pipeline/frame_pipeline.h"

#include <algorithm>
#include <filesystem>
#include <map>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/core/interrupt.h"
#include "modules/core/thread_pool.h"
#include "modules/image/image.h"

namespace retrotrack {

struct FramePipeline::Slot {
  DetectWorkspace workspace;
};

void PipelineOptions::Check() const {
  detect.Check();
  identify.Check();
  CHECK_OPTION("PipelineOptions", batch_frames, batch_frames >= 0);
}

FramePipeline::FramePipeline(const Dataset& dataset,
                             const std::vector<ObjectModel>& objects,
                             const std::vector<std::string>& object_sources,
                             const Network* network, const PipelineOptions& options)
    : dataset_(dataset), options_(options) {
  options_.Check();
  const size_t n = dataset.cameras.size();
  cameras_.assign(n, nullptr);
  width_.assign(n, 0);
  height_.assign(n, 0);
  if (network != nullptr) {
    std::map<std::string, const Camera*> by_id;
    for (const NetworkCamera& c : network->cameras) by_id[c.camera.id] = &c.camera;
    for (size_t c = 0; c < n; ++c) {
      auto it = by_id.find(dataset.cameras[c]);
      if (it == by_id.end() && options_.network_may_lack_cameras) continue;
      if (it == by_id.end()) {
        throw InputError("network: camera '" + dataset.cameras[c] +
                         "' of the dataset is missing");
      }
      cameras_[c] = it->second;
      width_[c] = it->second->width;
      height_[c] = it->second->height;
    }
  }
  if (!objects.empty()) {
    for (size_t c = 0; c < n; ++c) {
      identifiers_.push_back(std::make_unique<TargetIdentifier>(
          objects, options_.identify, object_sources));
    }
    // Naming splits merged blobs, so it needs the rejected ones too.
    options_.detect.keep_rejected = true;
  }
}

FramePipeline::~FramePipeline() = default;

std::string FramePipeline::SizeError(int frame, int camera, int width,
                                     int height) const {
  return dataset_.ImagePath(dataset_.cameras[camera], frame) + ": image is " +
         std::to_string(width) + "x" + std::to_string(height) + ", camera " +
         dataset_.cameras[camera] + " is " + std::to_string(width_[camera]) + "x" +
         std::to_string(height_[camera]);
}

void FramePipeline::ReadAndDetect(int frame, int camera, Slot* slot, CameraImage* out,
                                  Image* image) {
  *out = CameraImage();
  const std::string path = dataset_.ImagePath(dataset_.cameras[camera], frame);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return;  // no picture: not an error
  out->status = CameraImage::Status::kFailed;
  // With a network the sizes are known: a wrong image (or a header claiming
  // a bomb's size) is refused from its header, unread.
  ImageReadLimits limits;
  if (cameras_[camera] != nullptr) {
    limits.expected_width = width_[camera];
    limits.expected_height = height_[camera];
  }
  try {
    ReadImage(path, image, limits);
  } catch (const std::exception& e) {
    out->error = e.what();
    return;
  }
  out->width = image->width;
  out->height = image->height;
  DetectBlobs(*image, options_.detect, &slot->workspace, &out->blobs);
  out->status = CameraImage::Status::kOk;
}

void FramePipeline::NameImages(int camera, std::vector<FrameResult>* batch,
                               std::vector<Image>* images) {
  const size_t n_cameras = dataset_.cameras.size();
  for (size_t f = 0; f < batch->size(); ++f) {
    CameraImage& im = (*batch)[f].images[camera];
    if (im.status != CameraImage::Status::kOk) continue;
    // Without a network the first image of a camera fixes its size.
    if (width_[camera] == 0) {
      width_[camera] = im.width;
      height_[camera] = im.height;
    } else if (im.width != width_[camera] || im.height != height_[camera]) {
      im.status = CameraImage::Status::kFailed;
      im.error = SizeError((*batch)[f].frame->frame, camera, im.width, im.height);
      im.blobs.clear();
      continue;
    }
    if (identifiers_.empty()) continue;
    // Accepted blobs are named; merged ones may be split into the targets
    // they hold (appended to im.blobs, Blob::deblended).
    im.names = identifiers_[camera]->Identify((*images)[f * n_cameras + camera],
                                              &im.blobs, cameras_[camera], &im.stats);
  }
}

void FramePipeline::Run(const std::function<void(const FrameResult&)>& sink,
                        const std::function<void(int, int)>& progress) {
  ThreadPool& pool = GlobalThreadPool();
  while (static_cast<int>(slots_.size()) < pool.num_threads())
    slots_.push_back(std::make_unique<Slot>());
  const int n_cameras = static_cast<int>(dataset_.cameras.size());
  const int n_frames = static_cast<int>(dataset_.frames.size());
  if (n_cameras == 0) return;
  const int batch_frames =
      options_.batch_frames > 0
          ? options_.batch_frames
          : std::max(1, (pool.num_threads() + n_cameras - 1) / n_cameras);
  std::vector<Image> images(static_cast<size_t>(batch_frames) * n_cameras);
  std::vector<FrameResult> batch;
  for (int f0 = 0; f0 < n_frames; f0 += batch_frames) {
    ThrowIfInterrupted();  // between batches: every frame sunk is whole
    const int nb = std::min(batch_frames, n_frames - f0);
    batch.resize(nb);
    for (int f = 0; f < nb; ++f) {
      batch[f].frame = &dataset_.frames[f0 + f];
      batch[f].images.resize(n_cameras);
    }
    pool.ParallelFor(nb * n_cameras, [&](int i, int slot) {
      const int f = i / n_cameras, c = i % n_cameras;
      ReadAndDetect(batch[f].frame->frame, c, slots_[slot].get(), &batch[f].images[c],
                    &images[i]);
    });
    pool.ParallelFor(n_cameras, [&](int c, int) { NameImages(c, &batch, &images); });
    for (int f = 0; f < nb; ++f) {
      sink(batch[f]);
      if (progress) progress(f0 + f + 1, n_frames);
    }
  }
}

void ToDetections(const FrameResult& frame, const std::vector<std::string>& cameras,
                  std::vector<CameraDetections>* out) {
  THROW_CHECK_EQ(frame.images.size(), cameras.size());
  out->resize(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    const CameraImage& image = frame.images[c];
    CameraDetections& detections = (*out)[c];
    detections.blobs.clear();
    switch (image.status) {
      case CameraImage::Status::kMissing:
        detections.status = CameraDetections::Status::kMissing;
        continue;
      case CameraImage::Status::kFailed:
        detections.status = CameraDetections::Status::kFailed;
        continue;
      case CameraImage::Status::kOk:
        detections.status = CameraDetections::Status::kOk;
        break;
    }
    for (size_t i = 0; i < image.blobs.size(); ++i) {
      const Blob& b = image.blobs[i];
      if (b.reject != RejectReason::kNone) continue;
      Detection d;
      d.camera = cameras[c];
      d.frame = frame.frame->frame;
      d.u = b.u;
      d.v = b.v;
      d.name = image.names.empty() ? "" : image.names[i];
      d.diameter_px = b.diameter_px;
      d.peak = b.peak;
      d.quality = b.quality;
      d.sigma_px = b.sigma_px;
      d.major_px = b.major_px;
      d.minor_px = b.minor_px;
      d.angle_deg = b.angle_deg;
      d.deblended = b.deblended;
      RoundAsLogged(&d);
      detections.blobs.push_back(std::move(d));
    }
  }
}

}  // namespace retrotrack
