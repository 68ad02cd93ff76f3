// A network in other tools' formats (issue 13's exports).
//
// OpenCV: a FileStorage file (YAML, or XML/JSON by the file's extension)
// holding `cameras`, a sequence of maps, each with `id`, `image_width`,
// `image_height`, `camera_matrix` (3x3), `distortion_coefficients` (1xN,
// OpenCV's order, N = 5, 8, 12 or 14), and the camera's pose as `R` (3x3)
// and `T` (3x1, mm): x_camera = R x_world + T, as cv::stereoCalibrate's R
// and T; and `world`.
//
// COLMAP: a text model (cameras.txt, images.txt, points3D.txt, as COLMAP's
// model_converter writes and `colmap model_analyzer` reads). One camera per
// network camera, model FULL_OPENCV (fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6; the
// rational terms 0 for a 5-coefficient camera); one image per camera, named
// by its id, posed by T_camera_world (COLMAP's QW QX QY QZ TX TY TZ, mm),
// its keypoints the observations the adjustment kept; one 3D point per target
// per adjusted (frame, object) that two cameras or more saw (COLMAP's points
// are triangulated: its bundle adjuster aborts on a track of one; a target
// one camera saw stays an unlinked keypoint), at T_world_object * xyz,
// tracked by those cameras' keypoints, its error their mean reprojection
// error (px) through the network.
// COLMAP's pixel (0, 0) is the top-left pixel's corner, ours its centre
// (docs/FORMATS.md section 1): keypoints and cx, cy are written 0.5 larger.
//
// Usage:
//   WriteOpenCvNetwork("network.yaml", result.network);
//   ColmapExport e = WriteColmapModel("colmap/", result);  // CalibrationResult
//   for (const std::string& w : e.warnings) warn(w);
#pragma once

#include <string>
#include <vector>

#include "modules/bundle/adjust.h"
#include "modules/bundle/calibrate.h"
#include "modules/core/network.h"
#include "modules/core/rigid.h"

namespace retrotrack {

// IoError naming the file when it cannot be written.
void WriteOpenCvNetwork(const std::string& path, const Network& network);

// What a COLMAP model holds, and what it could not hold: one line per camera
// whose distortion has non-zero terms beyond FULL_OPENCV's 8 (thin prism,
// tilt), written without them.
struct ColmapExport {
  int cameras = 0, images = 0, points = 0;
  int keypoints = 0;     // the kept observations
  int observations = 0;  // the keypoints of a point (COLMAP's observations)
  std::vector<std::string> warnings;
};

// Writes dir/cameras.txt, dir/images.txt and dir/points3D.txt, creating dir
// (not its parents) if missing. observations index network.cameras (camera)
// and T_world_frames (frame, an adjusted (frame, object)'s pose in the
// network's world), as the adjusted NetworkProblem's do; rejected ones are
// left out. IoError naming the folder or file that cannot be made;
// InputError for an index out of range or a camera id COLMAP cannot read
// (empty, or with white space).
ColmapExport WriteColmapModel(
    const std::string& dir, const Network& network,
    const std::vector<Rigid3d>& T_world_frames,
    const std::vector<NetworkProblem::Observation>& observations);

// The same from a calibration (its network, T_world_object and observations).
ColmapExport WriteColmapModel(const std::string& dir, const CalibrationResult& result);

}  // namespace retrotrack
