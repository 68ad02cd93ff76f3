// Pose logs (spec section 7): one row per frame and object, T_world_object.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "modules/core/csv.h"
#include "modules/core/dataset.h"
#include "modules/core/rigid.h"

namespace retrotrack {

struct PoseRecord {
  int frame = 0;
  double time = 0.0;
  std::string object;
  std::string status = "ok";  // "ok" or why there is no pose
  Rigid3d T_world_object;     // meaningful when status == "ok"
  int targets = 0;            // targets used (0 when unknown)
  int cameras = 0;            // cameras used (0 when unknown)
  double rms_px = std::numeric_limits<double>::quiet_NaN();  // NaN: unknown
  Tags tags;
  // Spec section 7's uncertainty of an ok pose (NaN: not given).
  double sigma_t_mm = std::numeric_limits<double>::quiet_NaN();
  double sigma_r_deg = std::numeric_limits<double>::quiet_NaN();

  bool ok() const { return status == "ok"; }
};

class PoseLogWriter {
 public:
  explicit PoseLogWriter(const std::string& path);
  void Write(const PoseRecord& r);
  void Close();

 private:
  std::string path_;
  CsvWriter csv_;
  std::vector<std::string> fields_;  // reused by Write
};

// Reads a pose log, finding columns by name. For rows with status ok the pose
// comes from the quaternion when the qw..qz columns are there, else from
// x,y,z,rx,ry,rz. Throws FormatError naming file, line and column for a
// missing column, a non-numeric or NaN value in an ok row, a non-unit
// quaternion (|q| off 1 by more than 1e-3), or quaternion and Euler angles
// that disagree by more than 1 degree.
std::vector<PoseRecord> ReadPoseLog(const std::string& path);

}  // namespace retrotrack
