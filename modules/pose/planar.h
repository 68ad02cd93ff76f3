// Poses of a planar quadruple of targets (a coded tile's four dots) from
// their images in one camera: the seeds that naming and tracking grow from.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "modules/core/rigid.h"

namespace retrotrack {

// T_camera_object candidates of four coplanar object points xyz (mm) seen at
// normalized image coordinates xn (undistorted x/z, y/z). IPPE (Collins and
// Bartoli 2014) gives up to two; the second is kept only when it explains
// the four images about as well (within alternative_px, or three times the
// first's error). When IPPE misses the images by more than failure_px (OpenCV
// 4.6's canonicalisation of an obliquely seen plane), OpenCV's iterative
// solver gives the pose instead. Errors are measured in pixels of focal
// length focal_px. Poses with the object behind the camera are left out; a
// degenerate reading (near-collinear images) gives none.
std::vector<Rigid3d> PlanarPoses(const std::array<Eigen::Vector3d, 4>& xyz,
                                 const std::array<Eigen::Vector2d, 4>& xn,
                                 double focal_px, double alternative_px = 0.5,
                                 double failure_px = 1.0);

}  // namespace retrotrack
