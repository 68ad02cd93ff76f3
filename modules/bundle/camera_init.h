// One camera's intrinsics and its poses of a known object, from the images
// alone: the first step of network calibration (issue 13), which needs no
// starting values from the user.
//
// The object is not planar, so each image with enough of it spread in depth
// gives a projection matrix by the normalised direct linear transform
// (Hartley and Zisserman, section 4.4), and RQ decomposition splits it into
// intrinsics K and the object's pose. The images' focal lengths and principal
// points are combined by their medians (the DLT ignores the distortion, so
// each image's K is biased by where the object sat in the image; the median
// resists the worst). From there one Ceres adjustment per camera refines the
// full model (fx, fy, cx, cy, k1, k2, p1, p2, k3) together with every
// image's pose: first without k3 and in least squares, then all of it with a
// Huber loss.
//
// Usage:
//   std::vector<ObjectImage> images;  // per image: named targets of the object
//   CameraInit init;
//   if (InitializeCamera(images, width, height, CameraInitOptions(), &init))
//     init.camera, init.T_camera_object[i] (for images[init.used[i]]), init.rms_px
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/camera.h"
#include "modules/core/rigid.h"

namespace retrotrack {

// One image of a known object: its named targets (object frame) and their
// measured images.
struct ObjectImage {
  int frame = 0;
  std::vector<Eigen::Vector3d> xyz_object;
  std::vector<Eigen::Vector2d> uv_px;
  std::vector<double> sigma_px;  // empty: 1 px each

  void Add(const Eigen::Vector3d& xyz, const Eigen::Vector2d& uv, double sigma) {
    xyz_object.push_back(xyz);
    uv_px.push_back(uv);
    sigma_px.push_back(sigma);
  }
  int size() const { return static_cast<int>(uv_px.size()); }
};

// The projection matrix P (x ~ P X) of six or more points by the normalised
// DLT; false when the points are too few or (nearly) coplanar.
bool DltProjection(const std::vector<Eigen::Vector3d>& xyz,
                   const std::vector<Eigen::Vector2d>& uv,
                   Eigen::Matrix<double, 3, 4>* P);

// P = s K [R | t] with K upper triangular, positive diagonal, K(2,2) = 1, and
// R a rotation; false for a singular P.
bool DecomposeProjection(const Eigen::Matrix<double, 3, 4>& P, Eigen::Matrix3d* K,
                         Rigid3d* T_camera_object);

struct CameraInitOptions {
  int min_points = 8;  // named targets an image needs for its DLT
  // The object's spread across its thinnest direction against its widest
  // (singular values of the centred points): flatter images are skipped.
  double min_depth_ratio = 0.1;
  // Images whose DLT misses its own points by more than this (px RMS) are
  // left out of the medians (wrong names, a degenerate view).
  double max_dlt_rms_px = 20.0;
  int min_images = 3;  // images with a usable DLT the camera needs
  double huber_sigmas = 3.0;
  int max_iterations = 200;
  // Camera::Params indices held at their start (the DLT's medians for fx..cy,
  // 0 for the distortion).
  std::vector<int> fixed_intrinsics;

  void Check() const;  // OptionError naming the field
};

struct CameraInit {
  Camera camera;                         // id and size as given, model refined
  std::vector<int> used;                 // indices of the images used
  std::vector<Rigid3d> T_camera_object;  // for each used image
  int dlt_images = 0;                    // images whose DLT went into the medians
  Eigen::Vector4d dlt_median = Eigen::Vector4d::Zero();  // fx, fy, cx, cy
  int observations = 0;
  double rms_px = 0;  // image residual of the refined model, all observations
  double max_px = 0;
  std::string error;  // why not, when InitializeCamera returns false
};

// False (with init->error) when fewer than min_images images give a DLT.
bool InitializeCamera(const std::vector<ObjectImage>& images, int width, int height,
                      const CameraInitOptions& options, CameraInit* init);

}  // namespace retrotrack
