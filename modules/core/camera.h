// The `opencv` camera model (spec section 1): pinhole fx, fy, cx, cy with
// Brown-Conrady distortion [k1, k2, p1, p2, k3] in the order and meaning of
// cv::projectPoints:
//   x = X/Z, y = Y/Z, r2 = x^2 + y^2
//   x' = x (1 + k1 r2 + k2 r4 + k3 r6) + 2 p1 x y + p2 (r2 + 2 x^2)
//   y' = y (1 + k1 r2 + k2 r4 + k3 r6) + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx x' + cx,  v = fy y' + cy
// The projection is templated on the scalar so that it can be evaluated with
// Ceres' autodiff Jets (tests/core/camera_test.cc checks its derivatives that
// way; the network adjustment's cost functors are to use it). The pose
// refinement (modules/pose) and the prediction of target images call it on
// doubles. The parameter layout is kParams = [fx, fy, cx, cy, k1, k2, p1,
// p2, k3].
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>

namespace retrotrack {

// Distorts normalized image coordinates (x, y) -> (xd, yd).
template <typename T>
inline void OpenCVDistort(const T* dist, const T& x, const T& y, T* xd, T* yd) {
  const T& k1 = dist[0];
  const T& k2 = dist[1];
  const T& p1 = dist[2];
  const T& p2 = dist[3];
  const T& k3 = dist[4];
  const T x2 = x * x;
  const T y2 = y * y;
  const T xy = x * y;
  const T r2 = x2 + y2;
  const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
  *xd = x * radial + T(2) * p1 * xy + p2 * (r2 + T(2) * x2);
  *yd = y * radial + p1 * (r2 + T(2) * y2) + T(2) * p2 * xy;
}

// Projects a point in the camera frame to pixels. params: kParams layout.
// Returns false for points at or behind the camera centre (z <= 0); uv is then
// left unchanged.
template <typename T>
inline bool OpenCVProject(const T* params, const T* p_camera, T* uv) {
  if (!(p_camera[2] > T(0))) return false;
  const T x = p_camera[0] / p_camera[2];
  const T y = p_camera[1] / p_camera[2];
  T xd, yd;
  OpenCVDistort(params + 4, x, y, &xd, &yd);
  uv[0] = params[0] * xd + params[2];
  uv[1] = params[1] * yd + params[3];
  return true;
}

struct Camera {
  static constexpr int kNumParams = 9;

  std::string id;
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> distortion{0, 0, 0, 0, 0};  // k1, k2, p1, p2, k3

  std::array<double, kNumParams> Params() const;
  void SetParams(const double* params);

  // Pixel of a point given in the camera frame. Points at or behind the camera
  // return false.
  bool Project(const Eigen::Vector3d& p_camera, Eigen::Vector2d* uv) const;

  // Normalized coordinates (x/z, y/z, undistorted) -> pixels.
  Eigen::Vector2d NormalizedToImage(const Eigen::Vector2d& xy) const;

  // Pixels -> normalized coordinates, inverting the distortion by Newton's
  // method on the full model until the reprojection agrees to 1e-10 px. Beyond
  // the radius where the distortion stops being monotonic the result is the
  // nearest stationary solution.
  Eigen::Vector2d ImageToNormalized(const Eigen::Vector2d& uv) const;

  // The viewing ray (unit vector, camera frame) through a pixel.
  Eigen::Vector3d PixelRay(const Eigen::Vector2d& uv) const;

  bool IsInImage(const Eigen::Vector2d& uv, double margin_px = 0.0) const {
    return uv.x() >= -0.5 + margin_px && uv.y() >= -0.5 + margin_px &&
           uv.x() <= width - 0.5 - margin_px && uv.y() <= height - 0.5 - margin_px;
  }
};

}  // namespace retrotrack
