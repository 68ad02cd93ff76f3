// Naming targets in one image: which blob is which target of which object.
//
// Stages (identify.cc runs them in order; each lives in its own file):
//   1. Tiles (modules/codes). dot4 tiles are read from blob centres alone
//      (dot4_decode.h); AprilTag tiles at their dots (AprilTileReader:
//      four blobs, or three and a predicted corner, whose homography
//      places the tag's cells), the dots then matched to blobs
//      (apriltag_tile.h). A reading pairs a tile's four targets with four
//      blobs (-1 for a dot with no usable blob, its image predicted): a
//      seed. Tiles that look like one but read no code seed every AprilTag
//      tile in each rotation (uncoded seeds).
//   2. Pose (object_namer.cc, matching.cc; the pose maths in modules/pose).
//      Each seed gives the object's pose in the camera (IPPE on the
//      four coplanar dots, both solutions tried); the pose predicts every
//      target of the object that faces the camera, uncoded ones included,
//      which are matched to blobs with a gate and a separation test (the
//      nearest blob within the gate, the second one at least a gate farther,
//      and no other predicted target as near to that blob); PnP on all
//      matches refines the pose and matching is repeated with the final gate;
//      with intrinsics, a match its own leverage hides (its leave-one-out
//      residual) is dropped and the pose refitted. A pose is accepted only
//      when targets outside its seed tile confirm it (accept.min_confirming_targets)
//      at a small rms and it matches enough of what it predicts
//      (accept.min_coverage), and no competing pose of the object with conflicting
//      names comes close. Names come from the pose alone: a tile reading
//      that disagrees with it is dropped.
//   2a. A pose that fits but lacks confirmation or coverage may be confirmed
//      by the fits of stage 4 (split.confirm_by_fits).
//   3. Objects. A blob claimed by two objects loses both names.
//   4. Images without a blob of their own (split_images.cc: merged, or
//      too faint for the detector) of named objects are measured by
//      fitting their predicted images (split.enabled, split.hostless).
//   5. A tag read whose object went unnamed, its dots no usable blobs (film
//      too dim: specks), has its dots measured where the tag predicts them,
//      and stages 1-4 run again with them (measure_faint_tile_dots, with
//      intrinsics): kept if that names more and renames nothing.
// Without intrinsics (camera == nullptr, the calibration stage;
// focal_search.cc) the camera is taken as a pinhole with square pixels, the
// principal point at the image centre and no distortion; its focal length
// is found by a search over a geometric grid (the focal length that lets the
// most targets agree with the seeds' poses; once the camera has confident
// estimates, their median instead), then refined by golden-section
// search on the reprojection error, and gates are wider
// (match.gate_no_intrinsics_px) for the lens distortion this camera ignores.
// Objects need two or more tiles, or a tile and confirming uncoded targets,
// in view to be named (once the focal length is established, also targets
// stage 4 measures); lone tiles are not named unless
// accept.name_unconfirmed_tiles is set. The identifier learns each
// camera's focal length from image to image: use one per camera.
//
// Names are "object/target". Usage:
//   TargetIdentifier identifier(objects, IdentifyOptions(), files);  // validates codes
//   for each image: names = identifier.Identify(image, blobs, &camera, &stats);
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "modules/codes/apriltag_tile.h"
#include "modules/codes/codebook.h"
#include "modules/codes/dot4_decode.h"
#include "modules/core/camera.h"
#include "modules/core/object.h"
#include "modules/core/rigid.h"
#include "modules/detect/blob.h"
#include "modules/image/image.h"

namespace retrotrack {

namespace naming {
struct SplitResult;
class FocalHistory;
}  // namespace naming

// Matching a pose's predicted images to blobs (stage 2).
struct PoseMatchOptions {
  double gate_px = 1.5;                // final match gate, known intrinsics
  double gate_no_intrinsics_px = 2.5;  // without intrinsics (distortion not modelled)
  double seed_gate_factor = 3.0;  // first match from a seed's pose: gate times this
  // Final gate: this times the pose's rms, at most the gate.
  double rms_gate_factor = 4.0;
  double max_view_angle_deg = 85.0;  // discs seen more obliquely are not sought
  // A blob's axes against the target's predicted image: ratio of
  // (size + slack) within [1 / max_size_ratio, max_size_ratio]; and its
  // elongation, (minor + slack) / (major + slack), within a factor
  // max_elongation_ratio of the prediction's (a blob of two merged images,
  // centred between them, is elongated where a sphere's image is round).
  double max_size_ratio = 1.8;
  double size_slack_px = 1.5;
  double max_elongation_ratio = 1.55;

  void Check(const std::string& name = "PoseMatchOptions") const;
};

// When a pose's names are accepted (stage 2).
struct PoseAcceptOptions {
  double max_rms_px = 0.6;  // of an accepted pose, known intrinsics
  double max_rms_no_intrinsics_px = 1.0;
  int min_confirming_targets = 2;  // matched targets outside the seed tile
  // Without intrinsics: a pose needs a second agreeing tile reading and
  // min_confirming_targets, or this many confirming targets.
  int min_confirming_no_intrinsics = 8;
  // Matched targets against those the pose predicts in view (self-occlusion
  // by the object's body box is predicted, occlusion by other objects not).
  // With intrinsics, film seen obliquely counts less, as it is less surely
  // detected (its brightness falls steeply with the entrance angle): weight
  // 1 up to coverage_full_view_deg, falling linearly to
  // coverage_grazing_weight at coverage_grazing_view_deg. Left out entirely
  // (or at weights of 0.25-0.35), wrong poses of the artefact named cube
  // targets in the clutter test; at 0.5 and 0.6 none did.
  double min_coverage = 0.5;
  double coverage_full_view_deg = 60.0;
  double coverage_grazing_view_deg = 75.0;
  double coverage_grazing_weight = 0.6;
  // A competing pose with conflicting names and this fraction of the best
  // pose's matches makes the object ambiguous: nothing is named.
  double ambiguity_fraction = 0.7;
  bool name_unconfirmed_tiles = false;

  void Check(const std::string& name = "PoseAcceptOptions") const;
};

// Stage 4 (Identify with a blob list it may extend, and an image): targets
// of named objects merged into one blob with a neighbour are measured by
// fitting their predicted images (modules/detect/deblend.h), with the other
// blobs reaching into the window as context. A target is sought when its
// pose predicts it to max_gate_px over 4 sigmas; its gate is gate_px and
// those 4 sigmas in quadrature. An image is measured when its amplitude
// reaches min_amplitude of the brightest in the fit and min_amplitude_noise
// noise sigmas (summed over its pixels, 15 sigmas of the amplitude or more),
// its model's highest pixel min_contrast_dn over the background, and its
// centre sigma is at most max_sigma_px. The fit names its measured images
// only if the residuals are at most max_rms_noise noise sigmas plus
// max_rms_fraction of the brightest amplitude (the model's own error: a
// first-order edge, no pixel integration, a flat top) and every measured
// image lies within its gate; an image that is not measured (a target too
// faint to see) is left unnamed and does not block its neighbours.
struct SplitImagesOptions {
  bool enabled = true;
  // An object whose pose fits its matches but lacks confirmation
  // (accept.min_confirming_targets, outside its seed tile) or coverage
  // (accept.min_coverage) is named when the targets stage 4 measures at its
  // predicted images make up for it, for only one of its poses (or several
  // measuring the same targets at the same places: the best fitting one),
  // with no pose naming the blobs otherwise as good, and still after stage
  // 4 has fitted
  // every object's images: a lone tile in view whose neighbours are film at
  // grazing angles, too faint for the detector. With intrinsics, or once the
  // focal length is established.
  bool confirm_by_fits = true;
  // Also fit sought images that lie in no blob at all (film too faint for
  // the detector at a steep entrance angle), at the predicted place and shape
  // (common scale within 1.3), where some pixel of the predicted image rises
  // hostless_min_contrast_dn over the background (at 6 DN naming took 50%
  // longer for 0.1% more names).
  bool hostless = true;
  double hostless_min_contrast_dn = 10.0;
  double gate_px = 1.0;
  double max_gate_px = 2.0;
  double min_amplitude = 0.25;
  double min_amplitude_noise = 3.0;
  // Faint film at 70-80 degrees fits with sigmas of 0.25-0.4 px (5-8 noise
  // sigmas of peak); its sigma_px carries that to the solvers.
  double max_sigma_px = 0.4;
  double max_rms_noise = 2.5;
  double max_rms_fraction = 0.12;
  // Lower than IdentifyOptions::min_contrast_dn: a blob found without a
  // prior must stand out from glints and noise, a fit at a predicted place
  // and shape need only be significant. The fits name some targets whose
  // noise-free image is fainter than the truth's 10 DN visibility threshold:
  // they are those targets (bench codes counts them as `named faint`).
  double min_contrast_dn = 7.0;

  void Check(const std::string& name = "SplitImagesOptions") const;
};

// Without intrinsics: the focal length search.
struct FocalSearchOptions {
  // Image size when Identify is given no image.
  int image_width = 0;
  int image_height = 0;
  // The search range in image widths.
  double min_focal_widths = 0.4;
  double max_focal_widths = 10.0;
  // Confident focal estimates of earlier images (FocalHistory,
  // focal_search.h) that establish the focal length, and the half-width of
  // the bracket about it (1 + focal_tolerance either way), which moves on
  // while an image's minimum lies at its end.
  int min_focal_history = 3;
  double focal_tolerance = 0.05;

  void Check(const std::string& name = "FocalSearchOptions") const;
};

struct IdentifyOptions {
  Dot4DecodeOptions dot4;
  AprilTagOptions apriltag;
  AprilTileReadOptions apriltag_read;
  // Read AprilTag tiles when objects carry them and an image is given: at
  // the blobs (AprilTileReader), and with libapriltag on the whole image
  // when apriltag_whole_image is set (the earlier reader: about 150 times
  // the detection's time, and blind to small tags after its decimation).
  bool decode_apriltags = true;
  bool apriltag_whole_image = false;
  // Four blobs that look like an AprilTag tile whose tag does not read (too
  // small, too oblique) seed every AprilTag tile in each rotation; such a
  // pose is accepted only with a second agreeing tile reading, besides the
  // confirmation and coverage every pose needs.
  bool name_unread_apriltags = true;
  // Large blobs no reading covers (a tag's film, with the dots merged into
  // it or lost beside it) are searched by libapriltag in a crop about them,
  // at most this many per image; a tag read there seeds the pose from its
  // own corners, its dots predicted.
  int max_apriltag_film_crops = 6;
  // A tag read whose dots are no usable blob (film too faint for the
  // detector: its dots fragments of a few pixels) while its object goes
  // unnamed: its dots are measured where the tag predicts them (fits as in
  // stage 4, at the split options' contrast), and naming runs again with
  // them; kept only if that names more and renames nothing (stage 4's names
  // at the same places too). With intrinsics (a camera given) only.
  bool measure_faint_tile_dots = true;
  double min_blob_quality = 0.0;
  // Blobs whose peak rises less than this above their background (8-bit DN;
  // times 256 for 16-bit images) are not named: film near its entrance-angle
  // limit, too faint to be told from noise and glints, and not counted as
  // visible by the truth of the simulator either.
  double min_contrast_dn = 16.0;
  PoseMatchOptions match;
  PoseAcceptOptions accept;
  SplitImagesOptions split;
  FocalSearchOptions focal;

  void Check() const;  // OptionError naming the field ("IdentifyOptions.match.gate_px")
};

struct ObjectSighting {
  int object = 0;  // index into the objects
  Rigid3d T_camera_object;
  int targets = 0;  // named
  double rms_px = 0;
  int tiles_confirmed = 0;
  // A second pose names the same blobs alike but places the object's other
  // targets elsewhere (a face of tiles seen nearly frontally, nothing off it
  // in view): the names stand, the pose is one of the two.
  bool ambiguous_pose = false;
};

struct IdentifyStats {
  int blobs = 0;
  int usable_blobs = 0;
  int dot4_candidates = 0;      // quadruples reading as a code of the objects
  int apriltag_candidates = 0;  // four blobs about a film blob, sampled as a tag
  int apriltag_readings = 0;
  int apriltag_unread = 0;  // candidates that look like a tile but read no code
  int apriltag_crops =
      0;          // film blobs searched by libapriltag (max_apriltag_film_crops)
  int seeds = 0;  // tile readings with four blobs
  int tiles_confirmed = 0;  // readings whose four blobs got their names from the pose
  int tiles_dropped = 0;    // readings the pose disagreed with
  int conflicts = 0;        // blobs claimed by two objects (unnamed)
  int named = 0;
  int deblended =
      0;  // targets measured by stage 4's fits (merged blobs, images in none)
  int confirmed_by_fits = 0;  // objects named on the fits of stage 4 (confirm_by_fits)
  // Dots of tags read but too faint to be blobs, measured at their predicted
  // images and named in a second pass (measure_faint_tile_dots).
  int faint_tile_dots = 0;
  double focal_px = 0;  // the camera's, or the estimate without intrinsics (0: none)
  std::vector<ObjectSighting> sightings;
  double tiles_ms = 0;  // dot4 grouping and decoding
  double apriltag_ms = 0;
  double pose_ms = 0;   // stages 2 (with the focal search), 2a, 2b and 3
  double split_ms = 0;  // stage 4
  double total_ms = 0;
};

class TargetIdentifier {
 public:
  // Validates the codes (BuildCodeBook; FormatError naming sources[i] and the
  // tile) and keeps a copy of the objects.
  TargetIdentifier(const std::vector<ObjectModel>& objects,
                   const IdentifyOptions& options,
                   const std::vector<std::string>& sources = {});
  ~TargetIdentifier();

  // Names aligned with blobs ("object/target" or ""). `image` may be empty
  // (then no AprilTags are read); `camera` may be nullptr (see above).
  // Blobs the detector rejected may be included: they are never named, but
  // stage 4 splits merged ones. Not thread safe; it learns the camera's focal
  // length, so use one identifier per camera, called by one thread at a time.
  std::vector<std::string> Identify(const Image& image, const std::vector<Blob>& blobs,
                                    const Camera* camera,
                                    IdentifyStats* stats = nullptr);
  // The same with stage 4 (split.enabled and an image): the targets measured
  // from merged blobs are appended to *blobs (Blob::deblended) with their
  // names, and each blob they were split from is marked
  // RejectReason::kMerged (unnamed). Names aligned with *blobs.
  std::vector<std::string> Identify(const Image& image, std::vector<Blob>* blobs,
                                    const Camera* camera,
                                    IdentifyStats* stats = nullptr);

  const CodeBook& codebook() const { return codebook_; }
  const std::vector<ObjectModel>& objects() const { return objects_; }

 private:
  struct Work;  // buffers reused from image to image (identify.cc)
  // The dots of the last Run's tag readings with predicted corners whose
  // object went unnamed, measured at their predicted images (Blob::deblended).
  std::vector<Blob> FaintTileDots(const Image& image, const std::vector<Blob>& blobs,
                                  const std::vector<std::string>& names) const;
  // The stages; split (stage 4's output) may be nullptr: no stage 4.
  std::vector<std::string> Run(const Image& image, const std::vector<Blob>& blobs,
                               const Camera* camera, IdentifyStats* stats,
                               naming::SplitResult* split);
  // Stage 1: the seeds of the image's blobs (work_).
  void ReadTiles(const Image& image, const Camera& camera, bool intrinsics,
                 IdentifyStats* stats);
  std::vector<ObjectModel> objects_;
  IdentifyOptions options_;
  CodeBook codebook_;
  std::vector<double> dot4_diameter_mm_;            // by dot4 id, 0 when not used
  std::unique_ptr<AprilTagDecoder> apriltag_;       // whole image and film crops
  std::unique_ptr<AprilTagDecoder> apriltag_half_;  // large film crops, decimate 2
  std::unique_ptr<AprilTileReader> apriltag_reader_;
  std::pair<double, double> april_side_over_dot_{0, 0};  // min, max over the tiles
  std::unique_ptr<Work> work_;
  std::unique_ptr<naming::FocalHistory> focal_history_;  // without intrinsics
  // Blobs from this index on are FaintTileDots' (held to the split options'
  // contrast); none when it is the blobs' count or more.
  size_t faint_from_ = std::numeric_limits<size_t>::max();
};

// One-shot form of TargetIdentifier::Identify (validates the objects on every
// call; use the class for a stream of images).
std::vector<std::string> IdentifyTargets(const Image& image,
                                         const std::vector<Blob>& blobs,
                                         const std::vector<ObjectModel>& objects,
                                         const Camera* camera,
                                         const IdentifyOptions& options,
                                         IdentifyStats* stats = nullptr);

}  // namespace retrotrack
