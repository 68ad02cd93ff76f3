#include "modules/core/pose_log.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include "modules/core/errors.h"
#include "modules/core/file_kind.h"

namespace retrotrack {

namespace {

const std::vector<std::string> kPoseLogColumns = {
    "frame",   "time",    "object", "status", "x",          "y",          "z",
    "rx",      "ry",      "rz",     "qw",     "qx",         "qy",         "qz",
    "targets", "cameras", "rms_px", "tags",   "sigma_t_mm", "sigma_r_deg"};

// |q| may differ from 1 by the rounding of its printed digits: other tools
// write four decimals, as the spec's own example does (|q| = 0.99994 there).
// The quaternion is normalised after the check.
constexpr double kUnitQuaternionTolerance = 1e-3;
// Quaternion and Euler angles of a row describe the same rotation. Four
// printed decimals and hand-edited examples (the spec's differs by 0.6
// degrees) pass; a row whose two rotations are different poses does not.
constexpr double kMaxEulerQuaternionDisagreementDeg = 1.0;

std::string FormatSignificant(double value, int digits) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*g", digits, value);
  return text;
}

}  // namespace

PoseLogWriter::PoseLogWriter(const std::string& path)
    : path_(path), csv_(path, kPoseLogColumns), fields_(kPoseLogColumns.size()) {}

void PoseLogWriter::Write(const PoseRecord& r) {
  std::vector<std::string>& f = fields_;
  f[0] = std::to_string(r.frame);
  f[1] = FormatFixed(r.time, 6);
  f[2] = r.object;
  f[3] = r.status;
  if (r.ok()) {
    const Eigen::Vector3d& t = r.T_world_object.translation;
    const Eigen::Quaterniond q = CanonicalQuaternion(r.T_world_object.rotation);
    if (!t.allFinite() || !q.coeffs().allFinite()) {
      throw FormatError(path_ + ": frame " + std::to_string(r.frame) + ": object " +
                        r.object + ": status ok with a non-finite pose");
    }
    const Eigen::Vector3d euler = EulerXyzDegFromRotation(q.toRotationMatrix());
    for (int i = 0; i < 3; ++i) {
      f[4 + i] = FormatFixed(t[i], 4);
      f[7 + i] = FormatFixed(euler[i], 6);
    }
    f[10] = FormatFixed(q.w(), 9);
    f[11] = FormatFixed(q.x(), 9);
    f[12] = FormatFixed(q.y(), 9);
    f[13] = FormatFixed(q.z(), 9);
  } else {
    for (int i = 4; i < 14; ++i) f[i].clear();
  }
  f[14] = std::to_string(r.targets);
  f[15] = std::to_string(r.cameras);
  f[16] = FormatFixed(r.rms_px, 4);
  f[17] = TagsToString(r.tags);
  f[18] = r.ok() ? FormatSignificant(r.sigma_t_mm, 4) : "";
  f[19] = r.ok() ? FormatSignificant(r.sigma_r_deg, 4) : "";
  if (!std::isfinite(r.sigma_t_mm)) f[18].clear();
  if (!std::isfinite(r.sigma_r_deg)) f[19].clear();
  csv_.WriteRow(f);
}

void PoseLogWriter::Close() { csv_.Close(); }

std::vector<PoseRecord> ReadPoseLog(const std::string& path) {
  CsvReader csv(path, kPoseLogKind);
  const auto fail = [&](const std::string& column, const std::string& what) {
    throw FormatError(path + ": line " + std::to_string(csv.line()) + ": column " +
                      column + ": " + what);
  };
  const int frame_col = csv.RequireColumn("frame");
  const int time_col = csv.RequireColumn("time");
  const int object_col = csv.RequireColumn("object");
  const int status_col = csv.RequireColumn("status");
  const char* const kXyz[3] = {"x", "y", "z"};
  const char* const kEuler[3] = {"rx", "ry", "rz"};
  const char* const kQuaternion[4] = {"qw", "qx", "qy", "qz"};
  int xyz_col[3], euler_col[3] = {-1, -1, -1}, q_col[4] = {-1, -1, -1, -1};
  for (int i = 0; i < 3; ++i) xyz_col[i] = csv.RequireColumn(kXyz[i]);
  bool has_q = false, has_euler = false;
  for (int i = 0; i < 4; ++i) has_q = has_q || csv.Column(kQuaternion[i]) >= 0;
  for (int i = 0; i < 3; ++i) has_euler = has_euler || csv.Column(kEuler[i]) >= 0;
  // The rotation needs the quaternion or the Euler angles; a set that is
  // there must be whole.
  if (has_q) {
    for (int i = 0; i < 4; ++i) q_col[i] = csv.RequireColumn(kQuaternion[i]);
  }
  if (has_euler || !has_q) {
    for (int i = 0; i < 3; ++i) euler_col[i] = csv.RequireColumn(kEuler[i]);
    has_euler = true;
  }
  const int targets_col = csv.Column("targets");
  const int cameras_col = csv.Column("cameras");
  const int rms_col = csv.Column("rms_px");
  const int tags_col = csv.Column("tags");
  const int sigma_t_col = csv.Column("sigma_t_mm");
  const int sigma_r_col = csv.Column("sigma_r_deg");
  const auto optional_number = [&](const std::vector<std::string>& fields, int column,
                                   const char* name, double* value) {
    if (column < 0 || fields[column].empty() || fields[column] == "nan" ||
        fields[column] == "NaN") {
      return;
    }
    *value = csv.ParseDouble(fields[column], name);
  };

  const auto count = [&](const std::vector<std::string>& fields, int column,
                         const char* name) {
    if (column < 0 || fields[column].empty()) return 0;
    const long long n = csv.ParseInteger(fields[column], name);
    if (n < 0 || n > std::numeric_limits<int>::max()) {
      fail(name, "expected a count, got " + fields[column]);
    }
    return static_cast<int>(n);
  };

  std::vector<PoseRecord> records;
  std::vector<std::string> fields;
  while (csv.Next(&fields)) {
    PoseRecord r;
    const long long frame = csv.ParseInteger(fields[frame_col], "frame");
    if (frame < 0 || frame > std::numeric_limits<int>::max()) {
      fail("frame", "expected a non-negative frame number, got " + fields[frame_col]);
    }
    r.frame = static_cast<int>(frame);
    r.time = csv.ParseDouble(fields[time_col], "time");
    r.object = fields[object_col];
    if (r.object.empty()) fail("object", "empty object name");
    r.status = fields[status_col];
    if (r.status.empty()) fail("status", "empty status (expected ok or a reason)");

    if (r.ok()) {
      Eigen::Vector3d t;
      for (int i = 0; i < 3; ++i) t[i] = csv.ParseDouble(fields[xyz_col[i]], kXyz[i]);
      Eigen::Quaterniond q_euler = Eigen::Quaterniond::Identity();
      if (has_euler) {
        double e[3];
        for (int i = 0; i < 3; ++i) {
          e[i] = csv.ParseDouble(fields[euler_col[i]], kEuler[i]);
        }
        q_euler = Eigen::Quaterniond(RotationFromEulerXyzDeg(e[0], e[1], e[2]));
      }
      Eigen::Quaterniond q = q_euler;
      if (has_q) {
        double c[4];
        for (int i = 0; i < 4; ++i) {
          c[i] = csv.ParseDouble(fields[q_col[i]], kQuaternion[i]);
        }
        q = Eigen::Quaterniond(c[0], c[1], c[2], c[3]);
        if (!(std::fabs(q.norm() - 1.0) <= kUnitQuaternionTolerance)) {
          fail("qw", "quaternion (qw, qx, qy, qz) is not unit (|q| = " +
                         FormatSignificant(q.norm(), 12) + ")");
        }
        q.normalize();
        if (has_euler) {
          const double disagreement = RotationAngleDeg(q, q_euler);
          if (!(disagreement <= kMaxEulerQuaternionDisagreementDeg)) {
            fail("rx",
                 "Euler angles (rx, ry, rz) and quaternion (qw, qx, qy, qz) "
                 "disagree by " +
                     FormatSignificant(disagreement, 4) + " degrees");
          }
        }
      }
      r.T_world_object = Rigid3d(q, t);
    }

    r.targets = count(fields, targets_col, "targets");
    r.cameras = count(fields, cameras_col, "cameras");
    optional_number(fields, rms_col, "rms_px", &r.rms_px);
    optional_number(fields, sigma_t_col, "sigma_t_mm", &r.sigma_t_mm);
    optional_number(fields, sigma_r_col, "sigma_r_deg", &r.sigma_r_deg);
    if (tags_col >= 0) {
      try {
        r.tags = TagsFromString(fields[tags_col]);
      } catch (const FormatError& e) {
        fail("tags", e.what());
      }
    }
    records.push_back(std::move(r));
  }
  return records;
}

}  // namespace retrotrack
