// Where a constellation's targets appear in a camera at a given pose: the
// image centre, the ellipse a disc or sphere makes, whether the target is in
// view (facing the camera, not behind the object's own body, inside the
// image), and how precisely the pose that placed it predicts it (the pose's
// covariance carried to the image). Naming seeks blobs where these
// predictions fall; tracking will seek targets another camera named.
//
// Usage:
//   std::vector<TargetImage> images;          // reused between calls
//   PredictTargetImages(object, camera, T_camera_object, PredictOptions(), &images);
//   PredictImageSigmas(object, camera, T_camera_object, fitted, rms_px,
//                      PosePrior(), &images);  // images[t].sigma_px
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "modules/core/camera.h"
#include "modules/core/object.h"
#include "modules/core/rigid.h"

namespace retrotrack {

// A target's predicted image.
struct TargetImage {
  enum State : char {
    kOutOfView = 0,  // facing away, behind its body, outside the image
    kSought = 1,     // in view: a blob there may be it
    // Only just out of sight (beyond the view angle limit, up to grazing, or
    // a sphere at its body's edge): not sought, but a blob near it may be
    // its image, so it is no other target's.
    kNearlyHidden = 2,
    // In view, but the pose does not place it precisely (set by callers from
    // sigma_px): not sought.
    kImprecise = 3,
  };
  State state = kOutOfView;
  Eigen::Vector2d uv_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d size_px = Eigen::Vector2d::Zero();  // full axes: major, minor
  // Image direction of a disc's minor axis (its normal's tilt); zero for
  // spheres and discs seen face-on.
  Eigen::Vector2d minor_dir = Eigen::Vector2d::Zero();
  double view_cos = 1.0;  // cosine of a disc's view angle (1 for spheres)
  double sigma_px = 0.0;  // 1-sigma of uv_px, larger axis (PredictImageSigmas)

  // Half-extent of the image along the unit image direction u (inline:
  // matching calls it for every pair of predicted images).
  double RadiusAlong(const Eigen::Vector2d& u) const {
    const double a = 0.5 * size_px.x(), b = std::max(0.5 * size_px.y(), 1e-3);
    if (minor_dir.isZero()) return a;
    const double c = u.dot(minor_dir);
    return 1.0 / std::sqrt(c * c / (b * b) + (1.0 - c * c) / (a * a));
  }
};

struct PredictOptions {
  double max_view_angle_deg = 85.0;  // discs seen more obliquely: kNearlyHidden
  double min_view_cos = 0.02;        // discs at or beyond this: out of view
  // Image margin (px) a centre must keep from the image's edge; negative
  // lets centres just outside count (a gate reaches beyond the edge).
  double image_margin_px = 0.0;
  double body_shrink_mm = 0.3;  // targets on a body's faces are not behind it
  // A sphere seen within this of its body's edge is kNearlyHidden (hidden
  // from a slightly different pose).
  double limb_margin_mm = 2.0;
};

// One entry per target of `object` in *images (resized, storage reused).
void PredictTargetImages(const ObjectModel& object, const Camera& camera,
                         const Rigid3d& T_camera_object, const PredictOptions& options,
                         std::vector<TargetImage>* images);

// A weak prior on the pose added to the information of the fit: a face seen
// frontally leaves its tilt about its own centre unmeasured to first order,
// and targets on that face are still predicted to a fraction of a pixel,
// targets off it not at all.
struct PosePrior {
  double rotation_rad = 0.5;
  double translation_mm = 1e4;
};

// Sets images[t].sigma_px for every target t from the covariance of the pose
// fitted to the targets with fitted[t] >= 0 (Gauss-Newton normal matrix in
// normalized coordinates, residuals of rms_px per axis pair), plus the
// prior; infinity where the target is behind the camera or the normal matrix
// cannot be inverted. images must come from PredictTargetImages.
void PredictImageSigmas(const ObjectModel& object, const Camera& camera,
                        const Rigid3d& T_camera_object, const std::vector<int>& fitted,
                        double rms_px, const PosePrior& prior,
                        std::vector<TargetImage>* images);

// Largest eigenvalue of a symmetric 2x2 matrix.
double LargestEigenvalue(const Eigen::Matrix2d& S);

// True when target t of objects[o], at pose *T_camera_objects[o], is seen
// through the body of another object p with a pose (T_camera_objects[p]
// not null), or within the target's radius and margin_mm of that body.
bool HiddenByOtherBodies(const std::vector<ObjectModel>& objects,
                         const std::vector<const Rigid3d*>& T_camera_objects, int o,
                         int t, double margin_mm);

}  // namespace retrotrack
