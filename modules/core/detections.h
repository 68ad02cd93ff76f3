// Detections logs (spec section 6): one row per detected blob. Columns after
// the spec's eight: sigma_px (1-sigma of the centre from the noise model),
// major_px, minor_px, angle_deg (ellipse from second moments), flags.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "modules/core/csv.h"

namespace retrotrack {

struct Detection {
  std::string camera;
  int frame = 0;
  double u = 0, v = 0;
  std::string name;  // "object/target", "target", or empty
  double diameter_px = 0;
  double peak = 0;
  double quality = 0;  // 0..1
  double sigma_px = 0;
  double major_px = 0, minor_px = 0, angle_deg = 0;
  // Measured by fitting the predicted images of targets merged into one
  // blob (modules/detect/deblend.h), not by the blob detector.
  bool deblended = false;
};

// One camera's detections of a frame.
struct CameraDetections {
  enum class Status { kMissing, kFailed, kOk };
  Status status = Status::kMissing;  // kMissing: no image (not an error)
  std::vector<Detection> blobs;      // kOk: the image's detections
};

// The values as a detections log holds them (the writer's decimals, read
// back): what the frame pipeline hands on is then exactly what a node's log
// would give, so tracking from images and from logs agree to the last digit.
void RoundAsLogged(Detection* d);

class DetectionsWriter {
 public:
  explicit DetectionsWriter(const std::string& path);
  void Write(const Detection& d);
  void Close();

 private:
  CsvWriter csv_;
};

// Reads a whole detections log; columns after the spec's eight are optional.
// A value column that is absent leaves the field's default; an empty field
// (how the writer puts NaN) reads as NaN.
std::vector<Detection> ReadDetections(const std::string& path);

// Detections logs read frame by frame without holding them: a first pass
// indexes each file's runs of rows of one frame (rows in any order, so a
// node's log or several nodes' logs one after the other all work), then
// Read() gathers a frame's rows from every file. Memory holds the index (a
// few words per run) and one frame.
class DetectionsFrameReader {
 public:
  // paths: one or more logs; cameras: the dataset's, in its order. Rows of a
  // camera not in `cameras` are counted (unknown_camera_rows) and skipped.
  DetectionsFrameReader(const std::vector<std::string>& paths,
                        const std::vector<std::string>& cameras);
  ~DetectionsFrameReader();

  // (*images)[c] for cameras[c]: kOk with its rows when some file has rows
  // of that camera and frame, else kMissing. FormatError naming the file and
  // line for a malformed row.
  void Read(int frame, std::vector<CameraDetections>* images);

  bool HasFrame(int frame) const;
  std::vector<int> Frames() const;  // every frame with rows, ascending
  long long unknown_camera_rows() const { return unknown_camera_rows_; }
  const std::vector<std::string>& unknown_cameras() const { return unknown_cameras_; }

 private:
  struct File;
  std::vector<std::unique_ptr<File>> files_;
  std::vector<std::string> cameras_;
  long long unknown_camera_rows_ = 0;
  std::vector<std::string> unknown_cameras_;
};

}  // namespace retrotrack
