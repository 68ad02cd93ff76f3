// Trajectory export (spec section 11): one file per object, one line per ok
// pose, "time tx ty tz qx qy qz qw" (translation in metres, quaternion scalar
// last), as evo and other trajectory tools read TUM files.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "modules/core/output_file.h"
#include "modules/core/rigid.h"

namespace retrotrack {

class TumWriter {
 public:
  // Writes a comment line naming the object and the columns.
  TumWriter(const std::string& path, const std::string& object);
  ~TumWriter();
  TumWriter(const TumWriter&) = delete;
  TumWriter& operator=(const TumWriter&) = delete;

  void Write(double time_s, const Rigid3d& T_world_object);  // t in mm
  void Close();

 private:
  OutputFile file_;  // renamed into place by Close()
  bool closed_ = false;
};

struct TumPose {
  double time = 0;
  Rigid3d T_world_object;  // t in mm
};

// Reads a TUM file back (comments and blank lines skipped); FormatError
// naming the file and line for a malformed one: not exactly 8 finite numbers,
// a quaternion that is not unit, a line longer than kMaxLineBytes.
std::vector<TumPose> ReadTumFile(const std::string& path);

}  // namespace retrotrack
