#include "modules/pose/predict.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "modules/pose/refine.h"

namespace retrotrack {

void PredictTargetImages(const ObjectModel& object, const Camera& camera,
                         const Rigid3d& T, const PredictOptions& options,
                         std::vector<TargetImage>* images) {
  const size_t n = object.targets.size();
  images->resize(n);
  const auto params = camera.Params();
  const double cos_max_view = std::cos(options.max_view_angle_deg * M_PI / 180.0);
  const Eigen::Matrix3d R = T.RotationMatrix();
  const Eigen::Vector3d eye_object = -(R.transpose() * T.translation);
  for (size_t t = 0; t < n; ++t) {
    TargetImage& im = (*images)[t];
    im.state = TargetImage::kOutOfView;
    im.view_cos = 1.0;
    const Target& target = object.targets[t];
    const Eigen::Vector3d X = R * target.xyz + T.translation;
    if (X.z() <= 1.0) continue;
    TargetImage::State state = TargetImage::kSought;
    double c = 1.0;
    if (target.shape == TargetShape::kDisc) {
      c = -(R * target.normal).dot(X) / X.norm();
      if (c <= options.min_view_cos) continue;
      if (c < cos_max_view) state = TargetImage::kNearlyHidden;
      im.view_cos = c;
    } else if (object.body) {
      if (object.body->Blocks(eye_object, target.xyz, options.body_shrink_mm)) continue;
      // Seen within limb_margin_mm past the body's edge: hidden from a
      // slightly different pose (without intrinsics, a glint where such a
      // sphere, hidden, would be was named as it).
      if (object.body->Blocks(eye_object, target.xyz, -options.limb_margin_mm)) {
        state = TargetImage::kNearlyHidden;
      }
    }
    double uv[2];
    if (!OpenCVProject(params.data(), camera.num_distortion, X.data(), uv)) continue;
    im.uv_px = Eigen::Vector2d(uv[0], uv[1]);
    if (camera.width > 0 && !camera.IsInImage(im.uv_px, options.image_margin_px))
      continue;
    const double major = camera.fx * target.diameter_mm / X.z();
    im.size_px = Eigen::Vector2d(major, major * c);
    // A disc's image is foreshortened along the image of its normal.
    const Eigen::Vector3d normal = R * target.normal;
    const Eigen::Vector2d tilt(normal.x() - normal.z() * X.x() / X.z(),
                               normal.y() - normal.z() * X.y() / X.z());
    im.minor_dir = target.shape == TargetShape::kDisc && tilt.norm() > 1e-9
                       ? Eigen::Vector2d(tilt / tilt.norm())
                       : Eigen::Vector2d::Zero();
    im.state = state;
  }
}

double LargestEigenvalue(const Eigen::Matrix2d& S) {
  const double tr = S.trace(), det = S.determinant();
  return 0.5 * tr + std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
}

void PredictImageSigmas(const ObjectModel& object, const Camera& camera,
                        const Rigid3d& T, const std::vector<int>& fitted, double rms_px,
                        const PosePrior& prior, std::vector<TargetImage>* images) {
  const Eigen::Matrix3d R = T.RotationMatrix();
  auto jacobian = [&](const Eigen::Vector3d& xyz, Eigen::Matrix<double, 2, 6>* J) {
    const Eigen::Vector3d X = R * xyz + T.translation;
    if (!(X.z() > 1e-6)) return false;
    *J = NormalizedProjectionJacobian(X);
    return true;
  };
  Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 2, 6> J;
  for (size_t t = 0; t < fitted.size(); ++t) {
    if (fitted[t] < 0 || !jacobian(object.targets[t].xyz, &J)) continue;
    JtJ += J.transpose() * J;
  }
  for (TargetImage& im : *images) im.sigma_px = std::numeric_limits<double>::infinity();
  const double f = 0.5 * (camera.fx + camera.fy);
  const double noise = rms_px / f;  // normalized image units
  Eigen::Matrix<double, 6, 6> information = JtJ / (noise * noise);
  for (int k = 0; k < 3; ++k) {
    information(k, k) += 1.0 / (prior.rotation_rad * prior.rotation_rad);
    information(k + 3, k + 3) += 1.0 / (prior.translation_mm * prior.translation_mm);
  }
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(information);
  if (ldlt.info() != Eigen::Success) return;
  const Eigen::Matrix<double, 6, 6> C =
      ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  for (size_t t = 0; t < object.targets.size(); ++t) {
    if (!jacobian(object.targets[t].xyz, &J)) continue;
    (*images)[t].sigma_px =
        f * std::sqrt(std::max(0.0, LargestEigenvalue(J * C * J.transpose())));
  }
}

bool HiddenByOtherBodies(const std::vector<ObjectModel>& objects,
                         const std::vector<const Rigid3d*>& T_camera_objects, int o,
                         int t, double margin_mm) {
  const Target& target = objects[o].targets[t];
  const Eigen::Vector3d X = *T_camera_objects[o] * target.xyz;
  for (size_t p = 0; p < objects.size(); ++p) {
    if (static_cast<int>(p) == o || T_camera_objects[p] == nullptr || !objects[p].body)
      continue;
    const Rigid3d T_p_camera = T_camera_objects[p]->Inverse();
    if (objects[p].body->Blocks(T_p_camera.translation, T_p_camera * X,
                                -(0.5 * target.diameter_mm + margin_mm))) {
      return true;
    }
  }
  return false;
}

}  // namespace retrotrack
