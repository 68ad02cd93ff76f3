#include "modules/core/tum.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "modules/core/errors.h"

namespace retrotrack {

TumWriter::TumWriter(const std::string& path, const std::string& object) : path_(path) {
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) throw IoError(path + ": cannot write: " + std::strerror(errno));
  std::fprintf(file_,
               "# retrotrack trajectory of %s: time tx ty tz qx qy qz qw (s, m)\n",
               object.c_str());
}

TumWriter::~TumWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void TumWriter::Write(double time_s, const Rigid3d& T) {
  const Eigen::Quaterniond q = CanonicalQuaternion(T.rotation);
  const Eigen::Vector3d t = T.translation * 1e-3;
  std::fprintf(file_, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", time_s, t.x(), t.y(),
               t.z(), q.x(), q.y(), q.z(), q.w());
}

void TumWriter::Close() {
  if (file_ == nullptr) return;
  const bool failed = std::ferror(file_) != 0;
  const bool close_failed = std::fclose(file_) != 0;
  file_ = nullptr;
  if (failed || close_failed) throw IoError(path_ + ": write failed");
}

std::vector<TumPose> ReadTumFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open: " + std::strerror(errno));
  std::vector<TumPose> poses;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    std::istringstream fields(line);
    double v[8];
    for (double& x : v) {
      if (!(fields >> x)) {
        throw FormatError(path + ": line " + std::to_string(number) +
                          ": expected 8 numbers: time tx ty tz qx qy qz qw");
      }
    }
    TumPose p;
    p.time = v[0];
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(std::abs(q.norm() - 1.0) < 1e-3)) {
      throw FormatError(path + ": line " + std::to_string(number) +
                        ": quaternion is not unit");
    }
    p.T_world_object = Rigid3d(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]) * 1e3);
    poses.push_back(p);
  }
  return poses;
}

}  // namespace retrotrack
