// Recalibration from an earlier network (issue 13; `retrotrack calibrate
// --network OLD --check check.json`): a new network from a new dataset, in
// the earlier network's world, and which cameras moved (spec section 10).
//
// 1. Each (frame, object) is posed through the earlier network: from each
//    shared camera alone (SQPnP on the undistorted images, refined through
//    the full model), the camera that saw most of it giving the start, then
//    all shared cameras together with the cameras and intrinsics held
//    (adjust.h, Huber loss and rejection). These poses start steps 3 and 4.
// 2. Cameras the earlier network lacks start from their own images
//    (camera_init.h) and are placed from the objects' poses of step 1 (the
//    camera graph, with the world as one more "camera" that sees every posed
//    object).
// 3. The check: the poses of the cameras and objects adjusted from there
//    (the earlier poses, the poses of step 1) with the shared cameras'
//    intrinsics held at the earlier network's; the covariance of that
//    adjustment (covariance.h), and the alignment onto the earlier world on
//    the cameras that did not move with each camera's dt, dr and verdict
//    (moved_cameras.h). A knock moves a camera, not its lens; with the
//    intrinsics free too, a camera's pose trades off against its focal
//    length and principal point, and the poses are ten times less certain
//    (README: measured).
// 4. One adjustment of everything (intrinsics and poses of every camera,
//    the objects' poses per frame) from the check's: the new network, its
//    residuals rms_px_after, put in the earlier world so that the objects
//    it saw lie where the earlier network's unmoved cameras measure them
//    (step 1 through those cameras alone; the rigid fit of all the used
//    targets): the world the unmoved cameras fix, as they measure it.
//    rms_px_before: the used observations of each shared camera through the
//    earlier network and these poses (so a moved camera's misfit is not
//    spread over the poses of the others).
//
// Usage:
//   CalibrationResult result;                 // result.network: the earlier world
//   RecalibrationCheck check;
//   if (!RecalibrateNetwork(input, earlier, CalibrateOptions(),
//                           RecalibrateOptions(), &result, &check)) result.error
//   WriteNetworkCheck(path, ToNetworkCheck(earlier, result, check, earlier_path));
#pragma once

#include <string>
#include <vector>

#include "modules/bundle/calibrate.h"
#include "modules/bundle/covariance.h"
#include "modules/bundle/moved_cameras.h"
#include "modules/core/network_check.h"

namespace retrotrack {

struct RecalibrateOptions {
  MovedCameraOptions moved;
  CovarianceOptions covariance;
  // Named targets of an object a camera's image needs to pose it (step 1).
  int min_pose_targets = 6;
  // Step 3 holds the shared cameras' intrinsics (false: frees them as step 4
  // does, for comparison).
  bool check_with_lenses_held = true;

  void Check() const;  // OptionError naming the field
};

struct RecalibrationCheck {
  std::vector<int> reference;  // per camera: its index in the earlier network, or -1
  // Per camera: the new adjustment's used observations through the earlier
  // network (the objects' poses through its unmoved cameras), RMS px; 0 for
  // a camera it lacks.
  std::vector<double> rms_px_before;
  AdjustSummary before;          // the fit of those poses
  AdjustOptions held_adjust;     // step 3's adjustment
  AdjustSummary held;            // and its summary
  NetworkCovariance covariance;  // of step 3, in its own world
  NetworkAlignment alignment;    // step 3
};

// False (with result->error naming the cameras) when the earlier network
// shares no camera with the input, a camera cannot be started or placed,
// the covariance cannot be computed, or which cameras moved cannot be told.
bool RecalibrateNetwork(const CalibrationInput& input, const Network& reference,
                        const CalibrateOptions& options,
                        const RecalibrateOptions& recalibrate,
                        CalibrationResult* result, RecalibrationCheck* check);

// The check file (spec section 10) for the cameras both networks hold, with
// each one's sigmas and limits as extra keys; the cameras only one of them
// holds are listed as "new_cameras" and "cameras_not_seen".
NetworkCheck ToNetworkCheck(const Network& reference, const CalibrationResult& result,
                            const RecalibrationCheck& check,
                            const std::string& reference_path);

}  // namespace retrotrack
