#include "modules/core/camera.h"

#include <cmath>

#include <Eigen/LU>
#include <unsupported/Eigen/AutoDiff>

namespace retrotrack {

std::array<double, Camera::kNumParams> Camera::Params() const {
  std::array<double, kNumParams> params{};
  params[0] = fx;
  params[1] = fy;
  params[2] = cx;
  params[3] = cy;
  for (int i = 0; i < kMaxDistortion; ++i) params[4 + i] = distortion[i];
  return params;
}

void Camera::SetParams(const double* params) {
  fx = params[0];
  fy = params[1];
  cx = params[2];
  cy = params[3];
  for (int i = 0; i < num_distortion; ++i) distortion[i] = params[4 + i];
}

bool Camera::IsPinhole() const {
  for (double d : distortion) {
    if (d != 0.0) return false;
  }
  return true;
}

bool Camera::Project(const Eigen::Vector3d& p_camera, Eigen::Vector2d* uv) const {
  const auto params = Params();
  return OpenCVProject(params.data(), num_distortion, p_camera.data(), uv->data());
}

Eigen::Vector2d Camera::NormalizedToImage(const Eigen::Vector2d& xy) const {
  double xd, yd;
  OpenCVDistort(distortion.data(), num_distortion, xy.x(), xy.y(), &xd, &yd);
  return {fx * xd + cx, fy * yd + cy};
}

Eigen::Matrix2d Camera::DistortNormalized(const Eigen::Vector2d& xy,
                                          Eigen::Vector2d* distorted) const {
  Eigen::Matrix2d J;
  if (num_distortion == 5) {
    // The Brown-Conrady model's Jacobian in closed form (the hot path).
    const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2],
                 p2 = distortion[3], k3 = distortion[4];
    const double x = xy.x(), y = xy.y();
    const double x2 = x * x, y2 = y * y, xy2 = x * y, r2 = x2 + y2;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
    distorted->x() = x * radial + 2 * p1 * xy2 + p2 * (r2 + 2 * x2);
    distorted->y() = y * radial + p1 * (r2 + 2 * y2) + 2 * p2 * xy2;
    J(0, 0) = radial + 2 * x2 * dradial + 2 * p1 * y + 6 * p2 * x;
    J(0, 1) = 2 * xy2 * dradial + 2 * p1 * x + 2 * p2 * y;
    J(1, 0) = J(0, 1);
    J(1, 1) = radial + 2 * y2 * dradial + 6 * p1 * y + 2 * p2 * x;
    return J;
  }
  // The longer models by forward-mode automatic differentiation.
  using Dual = Eigen::AutoDiffScalar<Eigen::Vector2d>;
  std::array<Dual, kMaxDistortion> dist;
  for (int i = 0; i < kMaxDistortion; ++i) {
    dist[i] = Dual(distortion[i], Eigen::Vector2d::Zero());
  }
  const Dual x(xy.x(), 2, 0), y(xy.y(), 2, 1);
  Dual xd, yd;
  OpenCVDistort(dist.data(), num_distortion, x, y, &xd, &yd);
  *distorted = Eigen::Vector2d(xd.value(), yd.value());
  J.row(0) = xd.derivatives().transpose();
  J.row(1) = yd.derivatives().transpose();
  return J;
}

Eigen::Vector2d Camera::ImageToNormalized(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d target((uv.x() - cx) / fx, (uv.y() - cy) / fy);
  // A pinhole: Newton's method would return the target itself.
  if (IsPinhole()) return target;
  // Newton's method on F(x, y) = distort(x, y) - target with the analytic
  // Jacobian. Starts from the distorted point, which is within a few percent
  // of the answer for any lens a metrology camera uses.
  Eigen::Vector2d p = target;
  const double tol = 1e-11 / std::max(fx, fy);  // normalized units for 1e-11 px
  for (int iter = 0; iter < 50; ++iter) {
    Eigen::Vector2d d;
    const Eigen::Matrix2d J = DistortNormalized(p, &d);
    const Eigen::Vector2d f = d - target;
    const Eigen::Vector2d step = J.partialPivLu().solve(f);
    p -= step;
    if (step.norm() < tol && f.norm() < 1e-10 / std::max(fx, fy)) break;
  }
  return p;
}

Eigen::Vector3d Camera::PixelRay(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = ImageToNormalized(uv);
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
}

}  // namespace retrotrack
