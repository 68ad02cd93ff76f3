#include "modules/pose/planar.h"

#include <algorithm>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace retrotrack {

namespace {

Rigid3d FromRvecTvec(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Re(r, c) = R(r, c);
  }
  return Rigid3d::FromRotationTranslation(Re,
                                          Eigen::Vector3d(tvec[0], tvec[1], tvec[2]));
}

}  // namespace

std::vector<Rigid3d> PlanarPoses(const std::array<Eigen::Vector3d, 4>& xyz,
                                 const std::array<Eigen::Vector2d, 4>& xn,
                                 double focal_px, double alternative_px,
                                 double failure_px) {
  std::vector<cv::Point3d> X;
  std::vector<cv::Point2d> x;
  for (int k = 0; k < 4; ++k) {
    X.emplace_back(xyz[k].x(), xyz[k].y(), xyz[k].z());
    x.emplace_back(xn[k].x(), xn[k].y());
  }
  std::vector<cv::Mat> rvecs, tvecs;
  std::vector<double> errors;
  std::vector<Rigid3d> poses;
  try {
    cv::solvePnPGeneric(X, x, cv::Matx33d::eye(), cv::noArray(), rvecs, tvecs, false,
                        cv::SOLVEPNP_IPPE, cv::noArray(), cv::noArray(), errors);
  } catch (const cv::Exception&) {
    return poses;  // degenerate reading (near-collinear dots)
  }
  if (!errors.empty() && errors[0] * focal_px > failure_px) {
    cv::Mat rvec, tvec;
    // In pixel-sized units: the iterative solver (homography start, then
    // Levenberg-Marquardt) has tolerances in those.
    const double f = focal_px;
    std::vector<cv::Point2d> x_px;
    for (const cv::Point2d& p : x) x_px.emplace_back(f * p.x, f * p.y);
    const cv::Matx33d K(f, 0, 0, 0, f, 0, 0, 0, 1);
    try {
      if (cv::solvePnP(X, x_px, K, cv::noArray(), rvec, tvec, false,
                       cv::SOLVEPNP_ITERATIVE)) {
        rvecs.assign(1, rvec);
        tvecs.assign(1, tvec);
        errors.clear();
      }
    } catch (const cv::Exception&) {
      return poses;  // degenerate reading
    }
  }
  // Errors are normalized; 1 / focal_px is a pixel.
  if (rvecs.size() == 2 && errors.size() == 2 &&
      errors[1] * focal_px > std::max(alternative_px, 3.0 * errors[0] * focal_px)) {
    rvecs.resize(1);
  }
  for (size_t s = 0; s < rvecs.size(); ++s) {
    const cv::Vec3d r(rvecs[s]), t(tvecs[s]);
    if (t[2] > 0) poses.push_back(FromRvecTvec(r, t));
  }
  return poses;
}

}  // namespace retrotrack
