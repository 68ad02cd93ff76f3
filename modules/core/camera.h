// The `opencv` camera model (spec section 1): pinhole fx, fy, cx, cy with
// Brown-Conrady distortion [k1, k2, p1, p2, k3] in the order and meaning of
// cv::projectPoints, or one of OpenCV's longer lists (8, 12, 14 coefficients;
// OpenCVDistortN below):
//   x = X/Z, y = Y/Z, r2 = x^2 + y^2
//   x' = x (1 + k1 r2 + k2 r4 + k3 r6) + 2 p1 x y + p2 (r2 + 2 x^2)
//   y' = y (1 + k1 r2 + k2 r4 + k3 r6) + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx x' + cx,  v = fy y' + cy
// The projection is templated on the scalar so that it can be evaluated with
// Ceres' autodiff Jets (tests/core/camera_test.cc checks its derivatives that
// way; the network adjustment's cost functors are to use it). The pose
// refinement (modules/pose) and the prediction of target images call it on
// doubles. The parameter layout is [fx, fy, cx, cy, k1, k2, p1, p2, k3, k4,
// k5, k6, s1, s2, s3, s4, tauX, tauY] (Camera::Params).
#pragma once

#include <array>
#include <cmath>
#include <string>

#include <Eigen/Core>

namespace retrotrack {

// The number of distortion coefficients of a model: 5 (Brown-Conrady), 8
// (rational), 12 (thin prism) or 14 (tilted sensor), as OpenCV's lists.
inline bool IsDistortionCount(int n) { return n == 5 || n == 8 || n == 12 || n == 14; }

// Distorts normalized image coordinates (x, y) -> (xd, yd) with the first N
// coefficients of dist, N one of 5, 8, 12, 14, as cv::projectPoints:
//   radial = (1 + k1 r2 + k2 r4 + k3 r6) / (1 + k4 r2 + k5 r4 + k6 r6)
//   x' = x radial + 2 p1 x y + p2 (r2 + 2 x^2) + s1 r2 + s2 r4
//   y' = y radial + p1 (r2 + 2 y^2) + 2 p2 x y + s3 r2 + s4 r4
// then, with N = 14, the tilted sensor's projection of (x', y', 1) by
// R(tauX, tauY) (OpenCV's computeTiltProjectionMatrix). With the extra
// coefficients zero the longer models give the 5-coefficient result.
template <int N, typename T>
inline void OpenCVDistortN(const T* dist, const T& x, const T& y, T* xd, T* yd) {
  static_assert(N == 5 || N == 8 || N == 12 || N == 14, "5, 8, 12 or 14 coefficients");
  const T& k1 = dist[0];
  const T& k2 = dist[1];
  const T& p1 = dist[2];
  const T& p2 = dist[3];
  const T& k3 = dist[4];
  const T x2 = x * x;
  const T y2 = y * y;
  const T xy = x * y;
  const T r2 = x2 + y2;
  T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
  if constexpr (N >= 8) {
    radial = radial / (T(1) + r2 * (dist[5] + r2 * (dist[6] + r2 * dist[7])));
  }
  *xd = x * radial + T(2) * p1 * xy + p2 * (r2 + T(2) * x2);
  *yd = y * radial + p1 * (r2 + T(2) * y2) + T(2) * p2 * xy;
  if constexpr (N >= 12) {
    const T r4 = r2 * r2;
    *xd += dist[8] * r2 + dist[9] * r4;
    *yd += dist[10] * r2 + dist[11] * r4;
  }
  if constexpr (N == 14) {
    using std::cos;
    using std::sin;
    const T ctx = cos(dist[12]), stx = sin(dist[12]);
    const T cty = cos(dist[13]), sty = sin(dist[13]);
    // R = Ry(tauY) Rx(tauX) in OpenCV's convention, then the projection onto
    // the tilted plane: [[R22, 0, -R02], [0, R22, -R12], [0, 0, 1]] R.
    const T R[3][3] = {
        {cty, sty * stx, -sty * ctx}, {T(0), ctx, stx}, {sty, -cty * stx, cty * ctx}};
    T m[3][3];
    for (int c = 0; c < 3; ++c) {
      m[0][c] = R[2][2] * R[0][c] - R[0][2] * R[2][c];
      m[1][c] = R[2][2] * R[1][c] - R[1][2] * R[2][c];
      m[2][c] = R[2][c];
    }
    const T X = m[0][0] * *xd + m[0][1] * *yd + m[0][2];
    const T Y = m[1][0] * *xd + m[1][1] * *yd + m[1][2];
    const T Z = m[2][0] * *xd + m[2][1] * *yd + m[2][2];
    *xd = X / Z;
    *yd = Y / Z;
  }
}

// The same with the count n given at run time (IsDistortionCount(n)).
template <typename T>
inline void OpenCVDistort(const T* dist, int n, const T& x, const T& y, T* xd, T* yd) {
  switch (n) {
    case 14:
      return OpenCVDistortN<14>(dist, x, y, xd, yd);
    case 12:
      return OpenCVDistortN<12>(dist, x, y, xd, yd);
    case 8:
      return OpenCVDistortN<8>(dist, x, y, xd, yd);
    default:
      return OpenCVDistortN<5>(dist, x, y, xd, yd);
  }
}

// Projects a point in the camera frame to pixels. params: [fx, fy, cx, cy]
// and then N distortion coefficients (the Camera::Params layout). Returns
// false for points at or behind the camera centre (z <= 0); uv is then left
// unchanged.
template <int N, typename T>
inline bool OpenCVProjectN(const T* params, const T* p_camera, T* uv) {
  if (!(p_camera[2] > T(0))) return false;
  const T x = p_camera[0] / p_camera[2];
  const T y = p_camera[1] / p_camera[2];
  T xd, yd;
  OpenCVDistortN<N>(params + 4, x, y, &xd, &yd);
  uv[0] = params[0] * xd + params[2];
  uv[1] = params[1] * yd + params[3];
  return true;
}

template <typename T>
inline bool OpenCVProject(const T* params, int num_distortion, const T* p_camera,
                          T* uv) {
  switch (num_distortion) {
    case 14:
      return OpenCVProjectN<14>(params, p_camera, uv);
    case 12:
      return OpenCVProjectN<12>(params, p_camera, uv);
    case 8:
      return OpenCVProjectN<8>(params, p_camera, uv);
    default:
      return OpenCVProjectN<5>(params, p_camera, uv);
  }
}

struct Camera {
  // Params(): fx, fy, cx, cy and the 14 distortion coefficients of the
  // longest model; the first NumParams() are the camera's.
  static constexpr int kNumParams = 18;
  static constexpr int kMaxDistortion = 14;

  std::string id;
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // k1, k2, p1, p2, k3, then k4, k5, k6 (rational), s1, s2, s3, s4 (thin
  // prism), tauX, tauY (tilt, radians): the first num_distortion are the
  // model's, the rest 0.
  std::array<double, kMaxDistortion> distortion{};
  int num_distortion = 5;  // 5, 8, 12 or 14

  int NumParams() const { return 4 + num_distortion; }
  // True when every coefficient is 0 (a pinhole).
  bool IsPinhole() const;

  std::array<double, kNumParams> Params() const;
  void SetParams(const double* params);

  // Pixel of a point given in the camera frame. Points at or behind the camera
  // return false.
  bool Project(const Eigen::Vector3d& p_camera, Eigen::Vector2d* uv) const;

  // Normalized coordinates (x/z, y/z, undistorted) -> pixels.
  Eigen::Vector2d NormalizedToImage(const Eigen::Vector2d& xy) const;

  // Distorts normalized coordinates (Camera::NormalizedToImage before the
  // focal lengths) and returns the Jacobian d distorted / d xy.
  Eigen::Matrix2d DistortNormalized(const Eigen::Vector2d& xy,
                                    Eigen::Vector2d* distorted) const;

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
