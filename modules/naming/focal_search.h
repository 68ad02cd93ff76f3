// Internal to naming: the pose stage without intrinsics (the calibration
// stage's first pass). The camera is a pinhole with square pixels, the
// principal point at the image centre and no distortion; its focal length
// is the one of a geometric grid that lets the most targets agree with the
// seeds' poses, refined by golden-section search on the reprojection error
// of the matches. Gates are wider (match.gate_no_intrinsics_px) for the lens
// distortion this camera ignores.
#pragma once

#include <vector>

#include "modules/naming/pose_stage.h"

namespace retrotrack {
namespace naming {

// Confident focal estimates of a camera's earlier images: once there are
// FocalSearchOptions::min_focal_history of them, their median establishes
// the focal length, which replaces the grid search (the golden-section
// search then only follows this image within focal_tolerance) and lets
// poses be accepted as with intrinsics.
class FocalHistory {
 public:
  bool Established(const FocalSearchOptions& options) const {
    return static_cast<int>(focal_px_.size()) >= options.min_focal_history;
  }
  bool Empty() const { return focal_px_.empty(); }
  double Median() const;
  void Add(double focal_px);  // keeps the latest kSize

 private:
  static constexpr int kSize = 64;
  std::vector<double> focal_px_;
};

// Names with the camera `*model` (its size and principal point set): sets
// its focal length, feeds *history, and returns the pose stage's results
// (and, once the focal length is established and some object is named, the
// unconfirmed poses). Before the focal length is established, an image
// starts from the median of the camera's confident estimates so far, if it
// has any, and searches the grid only when that start makes it confident of
// nothing.
std::vector<PoseResult> NameWithoutIntrinsics(
    const NamingModel& model, const ImageBlobs& blobs, const std::vector<Seed>& seeds,
    Camera* camera, FocalHistory* history,
    std::vector<std::vector<PoseResult>>* unconfirmed);

}  // namespace naming
}  // namespace retrotrack
