#include "modules/core/tum.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>

#include "modules/core/csv.h"
#include "modules/core/errors.h"
#include "modules/core/limits.h"

namespace retrotrack {

TumWriter::TumWriter(const std::string& path, const std::string& object) : file_(path) {
  file_.Write("# retrotrack trajectory of " + object +
              ": time tx ty tz qx qy qz qw (s, m)\n");
  file_.EndHeader();
}

TumWriter::~TumWriter() = default;

void TumWriter::Write(double time_s, const Rigid3d& T) {
  if (closed_) throw IoError(file_.path() + ": write after close");
  const Eigen::Quaterniond q = CanonicalQuaternion(T.rotation);
  const Eigen::Vector3d t = T.translation * 1e-3;
  char line[256];
  const int n =
      std::snprintf(line, sizeof(line), "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                    time_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  if (n < 0 || n >= static_cast<int>(sizeof(line))) {
    throw IoError(file_.path() + ": a pose too large to write (time " +
                  std::to_string(time_s) + ")");
  }
  file_.Write(line, static_cast<size_t>(n));
}

void TumWriter::Close() {
  if (closed_) return;
  closed_ = true;
  file_.Commit();
}

std::vector<TumPose> ReadTumFile(const std::string& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw IoError(path + ": is a directory, expected a TUM trajectory");
  }
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) throw IoError(path + ": cannot open: " + std::strerror(errno));
  const std::unique_ptr<std::FILE, int (*)(std::FILE*)> closer(file, &std::fclose);
  std::vector<TumPose> poses;
  std::string line;
  int number = 0;
  while (true) {
    const LineRead read = ReadTextLine(file, &line, kMaxLineBytes);
    if (read == LineRead::kEnd) break;
    ++number;
    const std::string where = path + ": line " + std::to_string(number);
    if (read == LineRead::kTooLong) {
      throw FormatError(where + ": longer than " + std::to_string(kMaxLineBytes) +
                        " bytes (1 MiB): refused unread");
    }
    if (read == LineRead::kNulByte) {
      throw FormatError(where + ": holds a NUL byte: not a text file");
    }
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    std::istringstream fields(line);
    double v[8];
    for (double& x : v) {
      if (!(fields >> x) || !std::isfinite(x) || std::fabs(x) > kMaxNumberMagnitude) {
        throw FormatError(where +
                          ": expected 8 numbers (each at most 1e15 in magnitude): "
                          "time tx ty tz qx qy qz qw");
      }
    }
    std::string extra;
    if (fields >> extra) {
      throw FormatError(where +
                        ": more than 8 values (expected time tx ty tz qx qy qz qw)");
    }
    TumPose p;
    p.time = v[0];
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(std::abs(q.norm() - 1.0) < 1e-3)) {
      throw FormatError(where + ": quaternion is not unit");
    }
    p.T_world_object = Rigid3d(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]) * 1e3);
    poses.push_back(p);
  }
  if (std::ferror(file) != 0) {
    throw IoError(path + ": read error after line " + std::to_string(number));
  }
  return poses;
}

}  // namespace retrotrack
