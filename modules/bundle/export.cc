#include "modules/bundle/export.h"

#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <tuple>

#include <opencv2/core.hpp>

#include "modules/core/errors.h"
#include "modules/core/output_file.h"

namespace retrotrack {

void WriteOpenCvNetwork(const std::string& path, const Network& network) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::WRITE)) throw IoError(path + ": cannot write");
  } catch (const cv::Exception& e) {
    throw IoError(path + ": cannot write (" + e.what() + ")");
  }
  fs << "world" << network.world;
  fs << "cameras"
     << "[";
  for (const NetworkCamera& c : network.cameras) {
    const Camera& cam = c.camera;
    const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    const cv::Mat d =
        cv::Mat(std::vector<double>(cam.distortion.begin(),
                                    cam.distortion.begin() + cam.num_distortion),
                true)
            .reshape(1, 1);
    const Eigen::Matrix3d R = c.T_camera_world.RotationMatrix();
    cv::Matx33d Rcv;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) Rcv(i, j) = R(i, j);
    }
    const cv::Matx31d T(c.T_camera_world.translation.x(),
                        c.T_camera_world.translation.y(),
                        c.T_camera_world.translation.z());
    fs << "{"
       << "id" << cam.id << "image_width" << cam.width << "image_height" << cam.height
       << "camera_matrix" << cv::Mat(K) << "distortion_coefficients" << d << "R"
       << cv::Mat(Rcv) << "T" << cv::Mat(T) << "}";
  }
  fs << "]";
  fs.release();
}

namespace {

// FULL_OPENCV's distortion: k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV's first 8).
constexpr int kColmapDistortion = 8;
// COLMAP's pixel (0, 0) is the corner of the top-left pixel, ours its centre.
constexpr double kColmapPixelShift = 0.5;

// A 3D point of the model: the target at xyz_object of adjusted frame
// `frame`, and its track as (image index, point2D index) pairs.
struct ColmapPoint {
  int frame = 0;
  Eigen::Vector3d xyz_object;
  std::vector<std::pair<int, int>> track;
  double error_sum_px = 0;
  bool projected = true;  // every observation projects (error defined)
};

// One text file of the model, composed in memory and renamed into place
// complete by Close() (modules/core/output_file.h).
class ColmapFile {
 public:
  ColmapFile(const std::filesystem::path& dir, const char* name, const char* header)
      : path_((dir / name).string()) {
    out_.precision(17);
    out_ << header;
  }
  std::ostream& out() { return out_; }
  void Close() { WriteFileAtomically(path_, out_.str()); }

 private:
  std::string path_;
  std::ostringstream out_;
};

void CheckColmapInput(const std::string& dir, const Network& network, size_t frames,
                      const std::vector<NetworkProblem::Observation>& observations) {
  for (const NetworkCamera& c : network.cameras) {
    const std::string& id = c.camera.id;
    bool white = id.empty();
    for (char ch : id) white |= std::isspace(static_cast<unsigned char>(ch)) != 0;
    if (white) {
      throw InputError(dir + ": COLMAP model: camera '" + id +
                       "': an image name cannot be empty or hold white space");
    }
  }
  for (size_t i = 0; i < observations.size(); ++i) {
    const NetworkProblem::Observation& o = observations[i];
    if (o.camera < 0 || o.camera >= static_cast<int>(network.cameras.size()) ||
        o.frame < 0 || o.frame >= static_cast<int>(frames)) {
      throw InputError(dir + ": COLMAP model: observation " + std::to_string(i) +
                       ": camera or frame index out of range");
    }
  }
}

// cameras.txt; a warning per camera with terms FULL_OPENCV lacks.
void WriteColmapCameras(const std::filesystem::path& dir, const Network& network,
                        ColmapExport* summary) {
  ColmapFile file(dir, "cameras.txt",
                  "# Camera list with one line of data per camera:\n"
                  "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n");
  file.out() << "# Number of cameras: " << network.cameras.size() << "\n";
  for (size_t c = 0; c < network.cameras.size(); ++c) {
    const Camera& cam = network.cameras[c].camera;
    const auto& d = cam.distortion;
    file.out() << c + 1 << " FULL_OPENCV " << cam.width << " " << cam.height << " "
               << cam.fx << " " << cam.fy << " " << cam.cx + kColmapPixelShift << " "
               << cam.cy + kColmapPixelShift;
    for (int i = 0; i < kColmapDistortion; ++i)
      file.out() << " " << (i < cam.num_distortion ? d[i] : 0.0);
    file.out() << "\n";
    bool dropped = false;
    for (int i = kColmapDistortion; i < cam.num_distortion; ++i) dropped |= d[i] != 0;
    if (dropped) {
      summary->warnings.push_back(
          (dir / "cameras.txt").string() + ": camera " + cam.id +
          ": thin-prism/tilt distortion terms cannot be written (FULL_OPENCV holds "
          "k1 k2 p1 p2 k3 k4 k5 k6); written without them");
    }
  }
  file.Close();
  summary->cameras = static_cast<int>(network.cameras.size());
}

// The model's points in order of first sight and, per image, its kept
// observations as (keypoint, point index or -1).
struct ColmapTracks {
  std::vector<ColmapPoint> points;
  std::vector<std::vector<std::pair<Eigen::Vector2d, int>>> points2d;
  int keypoints = 0, observations = 0;
};

// Points seen by one camera only leave the model, their keypoints unlinked
// (-1): COLMAP's points are triangulated, and its bundle adjuster aborts on a
// track of one.
void DropSingleViewPoints(ColmapTracks* tracks) {
  std::vector<int> new_index(tracks->points.size(), -1);
  std::vector<ColmapPoint> kept;
  for (size_t i = 0; i < tracks->points.size(); ++i) {
    if (tracks->points[i].track.size() < 2) continue;
    new_index[i] = static_cast<int>(kept.size());
    kept.push_back(std::move(tracks->points[i]));
  }
  tracks->points = std::move(kept);
  tracks->observations = 0;
  for (auto& image : tracks->points2d) {
    for (auto& [uv, point] : image) {
      point = new_index[point];
      tracks->observations += point >= 0;
    }
  }
}

ColmapTracks CollectColmapTracks(
    const Network& network, const std::vector<Rigid3d>& T_world_frames,
    const std::vector<NetworkProblem::Observation>& observations) {
  ColmapTracks tracks;
  tracks.points2d.resize(network.cameras.size());
  // A target of a frame is the same point for every camera: the same object
  // coordinates, read from the same object model.
  std::map<std::tuple<int, double, double, double>, int> point_index;
  for (const NetworkProblem::Observation& o : observations) {
    if (o.rejected) continue;
    const Eigen::Vector3d& p = o.xyz_object;
    const auto [it, added] =
        point_index.emplace(std::make_tuple(o.frame, p.x(), p.y(), p.z()),
                            static_cast<int>(tracks.points.size()));
    if (added) tracks.points.push_back({o.frame, p, {}, 0.0, true});
    ColmapPoint& point = tracks.points[it->second];
    std::vector<std::pair<Eigen::Vector2d, int>>& image = tracks.points2d[o.camera];
    point.track.emplace_back(o.camera, static_cast<int>(image.size()));
    image.emplace_back(o.uv_px, it->second);
    const NetworkCamera& camera = network.cameras[o.camera];
    Eigen::Vector2d uv;
    if (camera.camera.Project(camera.T_camera_world * (T_world_frames[o.frame] * p),
                              &uv))
      point.error_sum_px += (uv - o.uv_px).norm();
    else
      point.projected = false;
    ++tracks.keypoints;
  }
  DropSingleViewPoints(&tracks);
  return tracks;
}

void WriteColmapImages(const std::filesystem::path& dir, const Network& network,
                       const ColmapTracks& tracks) {
  ColmapFile file(dir, "images.txt",
                  "# Image list with two lines of data per image:\n"
                  "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
                  "#   POINTS2D[] as (X, Y, POINT3D_ID)\n");
  file.out() << "# Number of images: " << network.cameras.size()
             << ", keypoints: " << tracks.keypoints
             << ", observations (of points): " << tracks.observations << "\n";
  for (size_t c = 0; c < network.cameras.size(); ++c) {
    const Rigid3d& T = network.cameras[c].T_camera_world;
    const Eigen::Quaterniond q = CanonicalQuaternion(T.rotation);
    file.out() << c + 1 << " " << q.w() << " " << q.x() << " " << q.y() << " " << q.z()
               << " " << T.translation.x() << " " << T.translation.y() << " "
               << T.translation.z() << " " << c + 1 << " "
               << network.cameras[c].camera.id << "\n";
    const char* separator = "";
    for (const auto& [uv, point] : tracks.points2d[c]) {
      file.out() << separator << uv.x() + kColmapPixelShift << " "
                 << uv.y() + kColmapPixelShift << " " << (point >= 0 ? point + 1 : -1);
      separator = " ";
    }
    file.out() << "\n";
  }
  file.Close();
}

void WriteColmapPoints(const std::filesystem::path& dir,
                       const std::vector<Rigid3d>& T_world_frames,
                       const ColmapTracks& tracks) {
  ColmapFile file(dir, "points3D.txt",
                  "# 3D point list with one line of data per point:\n"
                  "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, "
                  "POINT2D_IDX)\n");
  file.out() << "# Number of points: " << tracks.points.size() << "\n";
  for (size_t i = 0; i < tracks.points.size(); ++i) {
    const ColmapPoint& point = tracks.points[i];
    const Eigen::Vector3d X = T_world_frames[point.frame] * point.xyz_object;
    // -1 is COLMAP's "no error": a camera of the track sees the point from
    // behind.
    const double error =
        point.projected ? point.error_sum_px / point.track.size() : -1.0;
    file.out() << i + 1 << " " << X.x() << " " << X.y() << " " << X.z()
               << " 255 255 255 " << error;
    for (const auto& [image, index] : point.track)
      file.out() << " " << image + 1 << " " << index;
    file.out() << "\n";
  }
  file.Close();
}

}  // namespace

ColmapExport WriteColmapModel(
    const std::string& dir, const Network& network,
    const std::vector<Rigid3d>& T_world_frames,
    const std::vector<NetworkProblem::Observation>& observations) {
  CheckColmapInput(dir, network, T_world_frames.size(), observations);
  std::error_code error;
  std::filesystem::create_directory(dir, error);
  if (error) throw IoError(dir + ": cannot create the folder: " + error.message());
  ColmapExport summary;
  WriteColmapCameras(dir, network, &summary);
  const ColmapTracks tracks =
      CollectColmapTracks(network, T_world_frames, observations);
  WriteColmapImages(dir, network, tracks);
  WriteColmapPoints(dir, T_world_frames, tracks);
  summary.images = static_cast<int>(network.cameras.size());
  summary.points = static_cast<int>(tracks.points.size());
  summary.keypoints = tracks.keypoints;
  summary.observations = tracks.observations;
  return summary;
}

ColmapExport WriteColmapModel(const std::string& dir, const CalibrationResult& result) {
  std::vector<Rigid3d> T_world_frames;
  for (const std::pair<int, int>& fo : result.frame_objects)
    T_world_frames.push_back(result.T_world_object.at(fo));
  return WriteColmapModel(dir, result.network, T_world_frames,
                          result.problem.observations);
}

}  // namespace retrotrack
