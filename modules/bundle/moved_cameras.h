// Which cameras moved between an earlier network and a new one (issue 13,
// recalibration; spec section 10), and the new network expressed in the
// earlier one's world, fixed by the cameras that did not move.
//
// A camera's pose is seen as four points: its centre and the points at
// lever_mm along its three axes (lever_mm its working distance, so that a
// rotation weighs as much as the displacement it causes where the camera
// measures). The rigid transform (no scale: both networks take their scale
// from the same object file) that best maps the new network's points of a
// set S of cameras onto the earlier one's (Kabsch) aligns the networks; each
// camera then has dt (how far its centre is from where it was) and dr (the
// angle between its orientations). Their uncertainty comes from the new
// network's joint pose covariance (covariance.h) carried through the
// alignment and the residual by first-order propagation (numerical
// Jacobian), which is the same whatever camera held the adjustment's world;
// the earlier network, whose covariance a network file does not carry, is
// taken to be reference_variance_ratio times as uncertain (1: made the same
// way). sigma_dt is the square root of the trace of the centre residual's
// covariance (its expected length), sigma_dr the same for the rotation.
//
// A camera moved when dt exceeds both k_sigma sigma_dt and floor_mm, or dr
// both k_sigma sigma_dr and floor_mm / lever_mm (a rotation that displaces
// what the camera sees by floor_mm).
//
// S is found robustly: each shared camera alone aligns the networks (a
// hypothesis); the one under which most cameras have not moved wins (ties:
// the smaller sum of squared dt and dr over their limits); then S is the
// cameras that have not moved under the alignment on S, until S stops
// changing. S must hold at least two cameras and more than half of the
// shared ones; otherwise which cameras moved cannot be told.
//
// Usage:
//   NetworkAlignment alignment;
//   std::string error;
//   if (AlignOnUnmovedCameras(earlier, estimate, covariance.poses, lever_mm,
//                             MovedCameraOptions(), &alignment, &error))
//     alignment.T_reference_estimate, alignment.cameras[c].moved, .dt_mm ...
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/network.h"
#include "modules/core/rigid.h"

namespace retrotrack {

struct MovedCameraOptions {
  // The covariance predicts the spread of repeated calibrations to within a
  // few percent on projections (tests/bundle/covariance_test.cc); with sigma
  // the expected length of the move, 5 sigma leaves room for the errors of
  // real images the covariance does not know (centre biases of oblique
  // dots, a mis-stated sigma_px) and still flags a 1.5 mm knock at 25 sigma
  // (README: measured).
  double k_sigma = 5.0;
  // A move smaller than the network's accuracy target (0.015 mm RMS over
  // the volume, issue 13) changes no measurement that matters.
  double floor_mm = 0.015;
  double reference_variance_ratio = 1.0;
  int max_rounds = 10;

  void Check() const;  // OptionError naming the field
};

struct CameraMove {
  int reference = -1;  // index in the earlier network; -1: not in it
  double dt_mm = 0, dr_deg = 0;
  double sigma_dt_mm = 0, sigma_dr_deg = 0;
  double limit_dt_mm = 0, limit_dr_deg = 0;  // beyond which it moved
  double lever_mm = 0;
  bool moved = false;
};

struct NetworkAlignment {
  Rigid3d T_reference_estimate;     // estimate's world -> the earlier world
  std::vector<CameraMove> cameras;  // per camera of the estimate
  std::vector<int> unmoved;         // S: the estimate's cameras aligned on
  int rounds = 0;
  MovedCameraOptions options;  // as given
};

// pose_covariance: 6 rows per camera of the estimate (its T_camera_world
// block, reprojection.h), as NetworkCovariance::poses. lever_mm: per camera
// of the estimate, > 0. False (with *error naming the cameras) when fewer
// than two cameras are shared or S is too small.
bool AlignOnUnmovedCameras(const Network& reference, const Network& estimate,
                           const Eigen::MatrixXd& pose_covariance,
                           const std::vector<double>& lever_mm,
                           const MovedCameraOptions& options,
                           NetworkAlignment* alignment, std::string* error);

}  // namespace retrotrack
