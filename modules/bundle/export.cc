#include "modules/bundle/export.h"

#include <opencv2/core.hpp>

#include "modules/core/errors.h"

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

}  // namespace retrotrack
