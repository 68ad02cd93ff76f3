#include "modules/core/camera.h"

#include <cmath>

#include <Eigen/LU>

namespace retrotrack {

std::array<double, Camera::kNumParams> Camera::Params() const {
  return {fx,
          fy,
          cx,
          cy,
          distortion[0],
          distortion[1],
          distortion[2],
          distortion[3],
          distortion[4]};
}

void Camera::SetParams(const double* params) {
  fx = params[0];
  fy = params[1];
  cx = params[2];
  cy = params[3];
  for (int i = 0; i < 5; ++i) distortion[i] = params[4 + i];
}

bool Camera::Project(const Eigen::Vector3d& p_camera, Eigen::Vector2d* uv) const {
  const auto params = Params();
  return OpenCVProject(params.data(), p_camera.data(), uv->data());
}

Eigen::Vector2d Camera::NormalizedToImage(const Eigen::Vector2d& xy) const {
  double xd, yd;
  OpenCVDistort(distortion.data(), xy.x(), xy.y(), &xd, &yd);
  return {fx * xd + cx, fy * yd + cy};
}

Eigen::Vector2d Camera::ImageToNormalized(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d target((uv.x() - cx) / fx, (uv.y() - cy) / fy);
  // A pinhole: Newton's method would return the target itself.
  if (distortion == std::array<double, 5>{0, 0, 0, 0, 0}) return target;
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2],
               p2 = distortion[3], k3 = distortion[4];
  // Newton's method on F(x, y) = distort(x, y) - target with the analytic
  // Jacobian. Starts from the distorted point, which is within a few percent
  // of the answer for any lens a metrology camera uses.
  Eigen::Vector2d p = target;
  const double tol = 1e-11 / std::max(fx, fy);  // normalized units for 1e-11 px
  for (int iter = 0; iter < 50; ++iter) {
    const double x = p.x(), y = p.y();
    const double x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
    const double xd = x * radial + 2 * p1 * xy + p2 * (r2 + 2 * x2);
    const double yd = y * radial + p1 * (r2 + 2 * y2) + 2 * p2 * xy;
    const Eigen::Vector2d f(xd - target.x(), yd - target.y());
    Eigen::Matrix2d J;
    J(0, 0) = radial + 2 * x2 * dradial + 2 * p1 * y + 6 * p2 * x;
    J(0, 1) = 2 * xy * dradial + 2 * p1 * x + 2 * p2 * y;
    J(1, 0) = 2 * xy * dradial + 2 * p1 * x + 2 * p2 * y;
    J(1, 1) = radial + 2 * y2 * dradial + 6 * p1 * y + 2 * p2 * x;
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
