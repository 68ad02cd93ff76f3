// Internal to naming: the types the stages pass each other, and the pose
// stage (2) for one camera model, ObjectNamer: seeds -> poses -> matches ->
// accepted names. Nothing here keeps state between calls: a prediction is
// returned to the caller, who hands it to the matching.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "modules/codes/codebook.h"
#include "modules/core/camera.h"
#include "modules/core/object.h"
#include "modules/core/rigid.h"
#include "modules/detect/blob.h"
#include "modules/naming/blob_grid.h"
#include "modules/naming/identify.h"
#include "modules/pose/predict.h"

namespace retrotrack {
namespace naming {

// A tile reading: the tile (code book index) and the blob of each of its
// four targets, in the family's order.
struct Seed {
  int tile = 0;
  std::array<int, 4> blobs{};
  // False: four blobs that look like an AprilTag tile whose tag could not be
  // read, tried as this tile in this rotation (one seed per tile and
  // rotation); a pose grown from it needs a second agreeing reading.
  bool coded = true;
  // An AprilTag tile read with dots that are no usable blob (too faint,
  // merged, or a predicted corner): blobs[k] is -1, and the tag's
  // homography predicts the dot's image (pixels) in predicted_uv[k].
  std::array<Eigen::Vector2d, 4> predicted_uv{};
};

// A pose of one object and the matches it makes.
struct PoseResult {
  Rigid3d T_camera_object;
  std::vector<int> blob_of_target;  // -1: not matched
  int count = 0;
  int confirming = 0;      // matched targets outside the seed tile
  int seed_tile = -1;      // the tile reading the pose was grown from
  bool coded_seed = true;  // that reading's code was read (Seed::coded)
  // Another pose names the matched blobs alike but predicts other targets
  // elsewhere (a face seen nearly frontally); only the agreed names remain.
  std::vector<char> disputed;  // per target; empty when no rival disputes any
  double sought = 0;           // targets the pose predicts in view (CoverageWeight)
  int tiles = 0;  // tile readings of the object whose four blobs the pose names alike
  bool accepted = false;
  double rms_px = 0;
};

// The blobs of one image as the stages see them: centres, which may be
// named (accepted by the detector, bright enough, finite), and a grid of
// those for gated searches.
struct ImageBlobs {
  const std::vector<Blob>* blobs = nullptr;  // not owned
  std::vector<Eigen::Vector2d> uv;
  std::vector<char> usable;
  BlobGrid grid;
};

// What naming names with: fixed for a TargetIdentifier.
struct NamingModel {
  const std::vector<ObjectModel>& objects;
  const CodeBook& book;
  const IdentifyOptions& options;
};

// The camera model of one pass of the pose stage.
struct CameraSetup {
  Camera camera;
  bool intrinsics = true;  // accepted as with intrinsics (given, or focal established)
  bool lens_known = true;  // the camera's intrinsics were given (distortion modelled)
  double gate_px = 0;
  double max_rms_px = 0;
};

// An object's predicted images at one pose, and each sought target's gate.
struct Prediction {
  std::vector<TargetImage> images;
  std::vector<double> gate_px;
};

// The pose stage for one camera model.
class ObjectNamer {
 public:
  ObjectNamer(const NamingModel& model, const CameraSetup& setup,
              const ImageBlobs& blobs);

  // Pose hypotheses of a seed (IPPE: up to two).
  std::vector<Rigid3d> SeedPoses(const Seed& seed) const;

  // The object's images at pose T; every sought gate is the stage's.
  void Predict(const ObjectModel& object, const Rigid3d& T, Prediction* p) const;
  // Predict, then the image sigmas from residuals of rms_px (at least
  // kMinPredictionRmsPx) and each sought target's gate: `gate` and
  // kPredictionSigmas sigmas in quadrature, at most the stage's. Targets the
  // pose does not predict to within the stage's gate over kPredictionSigmas
  // sigmas (far from the matched ones: an extrapolation) are kImprecise and
  // not sought: a blob in their gate could be anything.
  void PredictWithSigmas(const ObjectModel& object, const Rigid3d& T,
                         const std::vector<int>& match, double rms_px, double gate,
                         Prediction* p) const;

  // Gated, separated matching of the predictions (see identify.h); with
  // per_target, each target's gate is p.gate_px. Returns the matches.
  int Match(const Prediction& p, double gate_all, double separation, bool per_target,
            std::vector<int>* blob_of_target) const;

  // Gauss-Newton (modules/pose/refine.h) on the undistorted normalized
  // reprojection error of the matches from T (seeds
  // come from IPPE, so the pose is close); false when it fails.
  bool Refine(const ObjectModel& object, const std::vector<int>& blob_of_target,
              Rigid3d* T) const;
  // Reprojection residuals of the matched targets through the full camera
  // model: RMS (returned), largest (max_px), how many (count). 1e9 if a
  // target falls behind.
  double Residuals(const ObjectModel& object, const Rigid3d& T,
                   const std::vector<int>& blob_of_target, int* count = nullptr,
                   double* max_px = nullptr) const;

  // Best accepted pose of an object from its seeds; false when there is none
  // or it is ambiguous. When none is accepted, the poses that fit their
  // matches but lack confirmation or coverage go to *unconfirmed (if given).
  bool NameObject(int object_index, const std::vector<Seed>& seeds, PoseResult* best,
                  std::vector<PoseResult>* unconfirmed = nullptr) const;

  // Sought targets of `object` at pose T with some usable blob within `gate`
  // (no separation or size test: the focal-length search); *scratch is the
  // caller's buffer for the prediction.
  int CountAgreeing(const ObjectModel& object, const Rigid3d& T, double gate,
                    Prediction* scratch) const;

  // Names of a and b (blob per target) that conflict: a target named two
  // blobs, or a blob named as two targets.
  static bool Conflicts(const std::vector<int>& a, const std::vector<int>& b);

  const Camera& camera() const { return setup_.camera; }

 private:
  bool Evaluate(const Seed& seed, const Rigid3d& T0, PoseResult* result) const;
  bool DropLeveragedOutliers(const ObjectModel& object, Rigid3d* T,
                             std::vector<int>* match,
                             std::vector<std::pair<int, int>>* dropped) const;
  int DropLocalOutliers(const Prediction& p, std::vector<int>* match) const;
  bool SizeAgrees(const Blob& blob, const Eigen::Vector2d& predicted) const;
  double CoverageWeight(double cos_view) const;
  int Confirming(const PoseResult& r) const;
  bool Accepted(const PoseResult& r) const;
  int TilesAgreeing(int object_index, const std::vector<Seed>& seeds,
                    const std::vector<int>& blob_of_target) const;
  // The winner among the fitting poses, with the rivals' disputes applied;
  // false when it is ambiguous or not accepted.
  bool ResolveRivals(int object_index, const std::vector<Seed>& seeds,
                     std::vector<PoseResult>* fitting, int top) const;

  const NamingModel& model_;
  CameraSetup setup_;
  const ImageBlobs& blobs_;
  std::vector<Eigen::Vector2d> xn_;  // undistorted normalized blob centres
  PredictOptions predict_;
};

// Gauss-Newton (modules/pose/refine.h) on the undistorted normalized
// reprojection error of the matches (blob b at xn[b]) from T; false when it
// fails or puts the object behind the camera. ObjectNamer::Refine. A
// step_tolerance >= 0 replaces PoseRefineOptions::step_tolerance (a start
// near the solution then stops early).
bool RefineMatches(const ObjectModel& object, const std::vector<int>& blob_of_target,
                   const std::vector<Eigen::Vector2d>& xn, Rigid3d* T,
                   double step_tolerance = -1);
// Reprojection residuals of the matches (blob b at uv[b]) through the full
// camera model; ObjectNamer::Residuals.
double MatchResiduals(const ObjectModel& object, const Camera& camera, const Rigid3d& T,
                      const std::vector<int>& blob_of_target,
                      const std::vector<Eigen::Vector2d>& uv, int* count = nullptr,
                      double* max_px = nullptr);

// Runs the pose stage for every object; results[o].count == 0 when object o
// is not named, and then (*unconfirmed)[o] holds its poses that fit but
// lack confirmation (if unconfirmed is given).
std::vector<PoseResult> NameAllObjects(
    const ObjectNamer& namer, size_t num_objects, const std::vector<Seed>& seeds,
    std::vector<std::vector<PoseResult>>* unconfirmed = nullptr);

// The objects' poses in results (nullptr where unnamed), for
// HiddenByOtherBodies.
std::vector<const Rigid3d*> NamedPoses(const std::vector<PoseResult>& results);

// Owner of each of n blobs: the object whose result matches it, -2 when two
// do, -1 when none.
std::vector<int> BlobOwners(const std::vector<PoseResult>& results, size_t n);

// A target is sought only where the pose predicts it to within the stage's
// gate over kPredictionSigmas sigmas, the sigmas from residuals of at least
// kMinPredictionRmsPx (a few matches can fit better than they measure); its
// gate is the final gate and kPredictionSigmas sigmas in quadrature.
constexpr double kPredictionSigmas = 4.0;
constexpr double kMinPredictionRmsPx = 0.1;
constexpr double kLimbMarginMm = 2.0;   // see PredictOptions::limb_margin_mm
constexpr double kMergeMarginPx = 1.0;  // images closer than this merge (PSF)

}  // namespace naming
}  // namespace retrotrack
