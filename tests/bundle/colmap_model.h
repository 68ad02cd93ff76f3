// Test helpers for COLMAP text models: the three files parsed back as
// COLMAP's format defines them (independently of the writer), and COLMAP
// itself run on a model (`colmap model_analyzer`, `colmap model_converter`,
// `colmap bundle_adjuster`)
// when the `colmap` executable is installed (Debian package colmap).
#pragma once

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "modules/core/network.h"

namespace retrotrack {
namespace testing_colmap {

struct ColmapCamera {
  int id = 0;
  std::string model;
  int width = 0, height = 0;
  std::vector<double> params;
};

struct ColmapImage {
  int id = 0;
  Eigen::Quaterniond q_camera_world;
  Eigen::Vector3d t_camera_world;
  int camera = 0;
  std::string name;
  std::vector<Eigen::Vector2d> xy;  // COLMAP's pixels: corner at (0, 0)
  std::vector<long> point3d;        // -1: none
};

struct ColmapPoint3D {
  Eigen::Vector3d xyz;
  double error = 0;
  std::vector<std::pair<int, int>> track;  // (image id, point2D index)
};

// The lines of a file that are neither comments nor (unless keep_empty)
// empty.
inline std::vector<std::string> DataLines(const std::string& path,
                                          bool keep_empty = false) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '#') continue;
    if (line.empty() && !keep_empty) continue;
    lines.push_back(line);
  }
  return lines;
}

inline std::map<int, ColmapCamera> ReadColmapCameras(const std::string& path) {
  std::map<int, ColmapCamera> cameras;
  for (const std::string& line : DataLines(path)) {
    std::istringstream s(line);
    ColmapCamera c;
    s >> c.id >> c.model >> c.width >> c.height;
    double p;
    while (s >> p) c.params.push_back(p);
    cameras[c.id] = c;
  }
  return cameras;
}

// Two lines per image; the second (its 2D points) may be empty.
inline std::map<int, ColmapImage> ReadColmapImages(const std::string& path) {
  std::map<int, ColmapImage> images;
  const std::vector<std::string> lines = DataLines(path, true);
  for (size_t i = 0; i + 1 < lines.size(); i += 2) {
    if (lines[i].empty()) {  // a stray blank line between images
      --i;
      continue;
    }
    std::istringstream s(lines[i]);
    ColmapImage image;
    double qw, qx, qy, qz;
    s >> image.id >> qw >> qx >> qy >> qz >> image.t_camera_world.x() >>
        image.t_camera_world.y() >> image.t_camera_world.z() >> image.camera >>
        image.name;
    image.q_camera_world = Eigen::Quaterniond(qw, qx, qy, qz);
    std::istringstream p(lines[i + 1]);
    double x, y;
    long id;
    while (p >> x >> y >> id) {
      image.xy.emplace_back(x, y);
      image.point3d.push_back(id);
    }
    images[image.id] = image;
  }
  return images;
}

inline std::map<long, ColmapPoint3D> ReadColmapPoints(const std::string& path) {
  std::map<long, ColmapPoint3D> points;
  for (const std::string& line : DataLines(path)) {
    std::istringstream s(line);
    long id;
    int r, g, b;
    ColmapPoint3D point;
    s >> id >> point.xyz.x() >> point.xyz.y() >> point.xyz.z() >> r >> g >> b >>
        point.error;
    int image, index;
    while (s >> image >> index) point.track.emplace_back(image, index);
    points[id] = point;
  }
  return points;
}

inline bool ColmapInstalled() {
  return std::system("command -v colmap >/dev/null 2>&1") == 0;
}

// A command's exit code and its stdout and stderr together.
inline int RunShell(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) output->append(buffer, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// What `colmap model_analyzer` says of a model.
struct ColmapAnalysis {
  int exit_code = -1;
  std::string output;
  long cameras = -1, images = -1, registered = -1, points = -1, observations = -1;
  double mean_error_px = -1;
};

inline ColmapAnalysis AnalyzeColmapModel(const std::string& dir) {
  ColmapAnalysis a;
  a.exit_code = RunShell("colmap model_analyzer --path '" + dir + "'", &a.output);
  const auto number = [&](const char* label) {
    std::smatch m;
    const std::regex re(std::string("\\b") + label + ": ([0-9.]+)");
    return std::regex_search(a.output, m, re) ? std::stod(m[1]) : -1.0;
  };
  a.cameras = static_cast<long>(number("Cameras"));
  a.images = static_cast<long>(number("Images"));
  a.registered = static_cast<long>(number("Registered images"));
  a.points = static_cast<long>(number("Points"));
  a.observations = static_cast<long>(number("Observations"));
  a.mean_error_px = number("Mean reprojection error");
  return a;
}

// `colmap model_converter` from in_dir to out_dir (created) as BIN.
inline int ConvertColmapModelToBinary(const std::string& in_dir,
                                      const std::string& out_dir, std::string* output) {
  return RunShell("mkdir -p '" + out_dir +
                      "' && colmap model_converter --input_path '" + in_dir +
                      "' --output_path '" + out_dir + "' --output_type BIN",
                  output);
}

// COLMAP's own reprojection error of a model: `colmap bundle_adjuster` with
// every camera held (only the points free), its "Initial cost", that is
// sqrt(sum of squared residuals / 2 / residuals) over every observation, in
// px, before any step; -1 when it fails or says nothing.
inline double ColmapInitialCostPx(const std::string& in_dir, const std::string& out_dir,
                                  std::string* output) {
  const int code =
      RunShell("mkdir -p '" + out_dir + "' && colmap bundle_adjuster --input_path '" +
                   in_dir + "' --output_path '" + out_dir +
                   "' --BundleAdjustment.refine_focal_length 0"
                   " --BundleAdjustment.refine_principal_point 0"
                   " --BundleAdjustment.refine_extra_params 0"
                   " --BundleAdjustment.refine_extrinsics 0"
                   " --BundleAdjustment.max_num_iterations 1",
               output);
  std::smatch m;
  const std::regex re("Initial cost : ([-+0-9.eE]+) \\[px\\]");
  if (code != 0 || !std::regex_search(*output, m, re)) return -1;
  return std::stod(m[1]);
}

// The model's reprojection error as we compute it from its files: each
// keypoint of a point against the point projected through our camera, in our
// pixels. sqrt(sum of squares / 2 / residuals), as COLMAP's bundle adjuster
// reports its cost.
inline double OurInitialCostPx(const std::string& dir, const Network& network) {
  const std::map<int, ColmapImage> images = ReadColmapImages(dir + "/images.txt");
  const std::map<long, ColmapPoint3D> points = ReadColmapPoints(dir + "/points3D.txt");
  double sum_squares = 0;
  int residuals = 0;
  for (const auto& [id, image] : images) {
    const NetworkCamera& node = network.cameras[id - 1];
    for (size_t k = 0; k < image.xy.size(); ++k) {
      if (image.point3d[k] == -1) continue;
      Eigen::Vector2d uv;
      if (!node.camera.Project(node.T_camera_world * points.at(image.point3d[k]).xyz,
                               &uv)) {
        return -1;
      }
      sum_squares += (uv - (image.xy[k] - Eigen::Vector2d(0.5, 0.5))).squaredNorm();
      residuals += 2;
    }
  }
  return std::sqrt(0.5 * sum_squares / residuals);
}

}  // namespace testing_colmap
}  // namespace retrotrack
