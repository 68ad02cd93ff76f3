// What a calibration can be trusted for (issue 13, results): per camera its
// reprojection RMS, observations, frames and the share of its image the
// observations cover (a 10 x 8 grid); per object its 3D residuals (each
// target triangulated from every camera that saw it in a frame, in the
// object's frame, against its coordinates) and how far it was tilted; and
// warnings, with advice, where the data cannot support the model.
//
// Usage:
//   const CalibrationQuality q = AssessCalibration(problem, object_of_frame,
//                                                  camera_ids, object_names);
//   for (const std::string& w : q.warnings) ...
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "modules/bundle/adjust.h"
#include "modules/bundle/diagnostics.h"

namespace retrotrack {

struct QualityOptions {
  int min_frames = 20;         // fewer: a warning
  int min_camera_frames = 10;  // per camera
  double min_coverage = 0.30;  // of the 10 x 8 cells
  double min_tilt_deg = 15.0;  // the object's largest turn from its mean
  int min_shared_frames = 3;   // frames two cameras share to count as linked
};

struct CameraQuality {
  std::string id;
  int observations = 0, rejected = 0, frames = 0;
  double rms_px = 0;
  ImageCoverage coverage;
  std::vector<std::string> linked;  // cameras sharing min_shared_frames frames
};

struct ObjectQuality {
  std::string name;
  int frames = 0;
  int points = 0;  // (frame, target)s triangulated from 2 or more cameras
  double rms_mm = 0, max_mm = 0;
  double tilt_deg = 0;  // largest angle of a frame's pose from the mean
};

struct CalibrationQuality {
  std::vector<CameraQuality> cameras;
  std::vector<ObjectQuality> objects;
  std::vector<std::string> warnings;
};

CalibrationQuality AssessCalibration(const NetworkProblem& problem,
                                     const std::vector<int>& object_of_frame,
                                     const std::vector<std::string>& camera_ids,
                                     const std::vector<std::string>& object_names,
                                     const QualityOptions& options = QualityOptions());

nlohmann::json CameraQualityJson(const CameraQuality& q);
nlohmann::json ObjectQualityJson(const ObjectQuality& q);

}  // namespace retrotrack
