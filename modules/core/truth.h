// Truth files of simulated datasets (spec section 5). The writer streams:
// poses and image points go to the file as frames are rendered, so memory
// does not grow with the length of a sequence.
#pragma once

#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/output_file.h"
#include "modules/core/rigid.h"

namespace retrotrack {

struct TruthPose {
  int frame = 0;
  std::map<std::string, Rigid3d> T_world_object;  // by object name
};

// One row of `image_points`: the projection of a target's centre through the
// camera model, the diameter of its image, and the extras that this project
// writes after them (see kImagePointExtras).
struct TruthImagePoint {
  std::string camera;
  int frame = 0;
  std::string target;  // "object/target"
  double u = 0, v = 0;
  double diameter_px = 0;
  // Extras: the offset of the noise-free intensity centroid from (u, v)
  // (perspective and distortion make a disc's image centroid differ from its
  // centre's projection), the peak of the noise-free image in DN, and the
  // viewing angle in degrees (0 = face on).
  double centroid_du = 0, centroid_dv = 0;
  double peak_dn = 0;
  double view_angle_deg = 0;
};

// Names of the extra values after the six of the spec, written to the file as
// "image_point_columns".
extern const char* const kImagePointColumns[10];

struct TruthTcp {
  std::string tool;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
};

struct Truth {
  Network network;
  std::map<std::string, ObjectModel> objects;
  std::vector<TruthPose> poses;
  std::optional<TruthTcp> tcp;
  std::vector<TruthImagePoint> image_points;
  // Extension of spec section 5: targets drawn in an image but too faint to
  // count as visible (the simulator's visibility threshold), same columns.
  // A scorer may accept their names without counting them as visible.
  std::vector<TruthImagePoint> faint_image_points;
};

Truth ReadTruthFile(const std::string& path);

// Streams a truth file. Usage:
//   TruthWriter w(path, network, objects, tcp);
//   for each frame: w.AddPose(pose); w.AddImagePoints(points);
//   w.Close();
// Poses go to the file at once; image points to a side file that Close()
// appends, so memory stays constant.
class TruthWriter {
 public:
  TruthWriter(const std::string& path, const Network& network,
              const std::map<std::string, ObjectModel>& objects,
              const std::optional<TruthTcp>& tcp);
  ~TruthWriter();
  TruthWriter(const TruthWriter&) = delete;
  TruthWriter& operator=(const TruthWriter&) = delete;

  void AddPose(const TruthPose& pose);
  void AddImagePoints(const std::vector<TruthImagePoint>& points);
  void AddFaintImagePoints(const std::vector<TruthImagePoint>& points);
  void Close();

 private:
  // Rows of `key` to its side file.
  void AddRows(const std::vector<TruthImagePoint>& points, const char* key,
               std::FILE* side, bool* first);

  std::string path_;
  std::string points_path_, faint_path_;
  std::unique_ptr<OutputFile> out_;  // the truth file, renamed into place by Close()
  std::FILE* file_ = nullptr;        // out_'s stream
  std::FILE* points_ = nullptr;
  std::FILE* faint_ = nullptr;
  bool first_pose_ = true;
  bool first_point_ = true;
  bool first_faint_ = true;
  std::string tcp_json_;
};

}  // namespace retrotrack
