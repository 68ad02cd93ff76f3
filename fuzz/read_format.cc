#include "fuzz/read_format.h"

#include <stdexcept>

#include "modules/core/dataset.h"
#include "modules/core/detections.h"
#include "modules/core/network.h"
#include "modules/core/network_check.h"
#include "modules/core/object.h"
#include "modules/core/pose_log.h"
#include "modules/core/tcp_report.h"
#include "modules/core/truth.h"
#include "modules/core/tum.h"

namespace retrotrack {

const std::vector<std::string>& SpecFormats() {
  static const std::vector<std::string> formats = {
      "object",   "network",    "dataset",       "truth", "detections",
      "pose_log", "tcp_report", "network_check", "tum"};
  return formats;
}

std::string ReadSpecFile(const std::string& format, const std::string& path) {
  if (format == "object") {
    const ObjectModel object = ReadObjectFile(path);
    for (const Target& t : object.targets) (void)object.FindTarget(t.name);
    return std::to_string(object.targets.size()) + " targets";
  }
  if (format == "network") {
    const Network network = ReadNetworkFile(path);
    for (const NetworkCamera& c : network.cameras) {
      (void)network.FindCamera(c.camera.id);
      // Through the lens model both ways, at a point and at the corner.
      Eigen::Vector2d uv;
      if (c.camera.Project(Eigen::Vector3d(0.1, -0.2, 1.0), &uv)) {
        (void)c.camera.ImageToNormalized(uv);
      }
      (void)c.camera.PixelRay(
          Eigen::Vector2d(c.camera.width - 0.5, c.camera.height - 0.5));
    }
    return std::to_string(network.cameras.size()) + " cameras";
  }
  if (format == "dataset") {
    const Dataset dataset = ReadDataset(path);
    for (const FrameInfo& f : dataset.frames) {
      for (const std::string& c : dataset.cameras) (void)dataset.ImagePath(c, f.frame);
    }
    // Streamed, as `track --detections` reads it: the same frames, or a
    // finding.
    size_t seen = 0;
    (void)ReadDatasetHeader(path, [&](const FrameInfo&) { ++seen; });
    DatasetFrameReader frames(path);
    FrameInfo f;
    size_t k = 0;
    while (frames.Next(&f)) {
      if (k >= dataset.frames.size() || f.frame != dataset.frames[k].frame ||
          !(f.time == dataset.frames[k].time) || !(f.tags == dataset.frames[k].tags)) {
        throw std::logic_error("streamed frame " + std::to_string(k) + " differs");
      }
      ++k;
    }
    if (k != dataset.frames.size() || seen != k) {
      throw std::logic_error("streamed " + std::to_string(k) + " frames of " +
                             std::to_string(dataset.frames.size()));
    }
    return std::to_string(dataset.frames.size()) + " frames";
  }
  if (format == "truth") {
    const Truth truth = ReadTruthFile(path);
    return std::to_string(truth.poses.size()) + " poses, " +
           std::to_string(truth.image_points.size()) + " image points";
  }
  if (format == "detections") {
    const std::vector<Detection> rows = ReadDetections(path);
    // And frame by frame, as tracking from logs reads them.
    std::vector<std::string> cameras;
    for (const Detection& d : rows) {
      if (cameras.size() < 8 && d.camera.size() < 64) cameras.push_back(d.camera);
    }
    DetectionsFrameReader frames({path}, cameras);
    std::vector<CameraDetections> images;
    for (int frame : frames.frames().Frames()) frames.Read(frame, &images);
    return std::to_string(rows.size()) + " detections";
  }
  if (format == "pose_log") return std::to_string(ReadPoseLog(path).size()) + " rows";
  if (format == "tcp_report") {
    return std::to_string(ReadTcpReport(path).methods.size()) + " methods";
  }
  if (format == "network_check") {
    return std::to_string(ReadNetworkCheck(path).cameras.size()) + " cameras";
  }
  if (format == "tum") return std::to_string(ReadTumFile(path).size()) + " poses";
  throw std::invalid_argument("unknown format '" + format + "'");
}

}  // namespace retrotrack
