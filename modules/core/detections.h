// Detections logs (spec section 6): one row per detected blob. Columns after
// the spec's eight: sigma_px (1-sigma of the centre from the noise model),
// major_px, minor_px, angle_deg (ellipse from second moments), flags.
#pragma once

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

}  // namespace retrotrack
