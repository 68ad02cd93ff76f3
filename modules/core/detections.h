// Detections logs (spec section 6): one row per detected blob. Columns after
// the spec's eight: sigma_px (1-sigma of the centre from the noise model),
// major_px, minor_px, angle_deg (ellipse from second moments), flags.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "modules/core/csv.h"
#include "modules/core/frame_set.h"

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
// checks each file's frame column and notes where its runs of rows of one
// frame begin, then Read() gathers a frame's rows from every file. A file
// in frame order (a node's log) keeps a checkpoint every kCheckpointRuns
// runs and a cursor, so reading its frames in order streams it and its
// memory does not grow with its length; a file out of frame order (logs
// joined one after the other) keeps every run (about 20 bytes each), so
// rows in any order still work.
class DetectionsFrameReader {
 public:
  static constexpr int kCheckpointRuns = 64;

  // paths: one or more logs; cameras: the dataset's, in its order. Rows of a
  // camera not in `cameras` are counted (unknown_camera_rows) and skipped.
  DetectionsFrameReader(const std::vector<std::string>& paths,
                        const std::vector<std::string>& cameras);
  ~DetectionsFrameReader();

  // (*images)[c] for cameras[c]: kOk with its rows when some file has rows
  // of that camera and frame, else kMissing. FormatError naming the file and
  // line for a malformed row.
  void Read(int frame, std::vector<CameraDetections>* images);

  bool HasFrame(int frame) const { return frames_.Contains(frame); }
  const FrameSet& frames() const { return frames_; }  // every frame with rows
  long long unknown_camera_rows() const { return unknown_camera_rows_; }
  const std::vector<std::string>& unknown_cameras() const { return unknown_cameras_; }
  // Files kept whole in the index because their rows are not in frame order.
  int unordered_files() const;

 private:
  struct File;
  void AddRow(const Detection& d, std::vector<CameraDetections>* images, int* last);

  std::vector<std::unique_ptr<File>> files_;
  std::vector<std::string> cameras_;
  FrameSet frames_;
  long long unknown_camera_rows_ = 0;
  std::vector<std::string> unknown_cameras_;
};

}  // namespace retrotrack
