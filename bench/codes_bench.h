// `retrotrack bench codes`: target naming on rendered images. The simulated
// cell's cameras look at the cube and the artefact at random poses in the
// working volume (ImageRenderer, glints and noise on), DetectBlobs finds the
// blobs and TargetIdentifier names them, with the true intrinsics and
// without (camera == nullptr). Every truth-visible target (truth image
// points of the image) is scored: detected (an accepted blob is its image),
// named correctly, and every named blob that is not the image of the target
// it is named after is a wrong name. Also used by tests/naming.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "modules/core/rigid.h"

namespace retrotrack {

struct CodesBenchOptions {
  int scenes = 500;  // each seen by every camera of the cell
  int cameras = 4;
  uint64_t seed = 1;
  // Scenes are named in this many independent streams, each with its own
  // identifiers (without intrinsics one per camera, learning its focal
  // length over the stream's scenes): fixed, so that the figures do not
  // depend on the core count.
  int streams = 2;
  bool without_intrinsics = true;  // also name with camera == nullptr
  bool json = false;
  int print_wrong = 10;  // examples of wrong names printed
  int print_missed = 0;  // examples of detected but unnamed targets printed
  int dump_scene = -1;   // >= 0: print truth, blobs and names of this scene

  void Check() const;  // OptionError naming the field
};

// Outcome of one naming mode over all views.
struct NamingTally {
  long long images = 0;
  long long visible = 0;   // truth image points
  long long detected = 0;  // of those, with an accepted blob of their own
  long long named = 0;     // named correctly (their blob carries their name)
  long long wrong = 0;     // named blobs that are not the image of that target
  // Named blobs that are the image of that target, drawn but too faint for
  // the truth to list (ImageRenderer::faint): neither wrong nor visible.
  long long named_faint = 0;
  long long biased = 0;  // named correctly but the blob centre is off (merged images)
  // Detected but unnamed, by cause: the object got no name in the image, or
  // it did and this target was not matched.
  long long missed_object_unnamed = 0;
  long long missed_no_tile =
      0;  // of those: no tile of the object had its four dots detected
  long long missed_target = 0;
  // Blobs made by stage 4's fits (merged blobs split, images in none).
  long long deblended = 0;
  long long deblended_named = 0;  // of those, named correctly: their centre errors
  double deblended_err2 = 0, deblended_max = 0;
  double err2 = 0;  // centre errors of the other correctly named blobs
  // Visible but not detected, by cause: inside an accepted blob that is not
  // its image (merged with a neighbour), inside a rejected component (by
  // RejectReason), or no component at all (below threshold).
  long long undetected_in_blob = 0;
  long long undetected_of_named_object = 0;
  long long undetected_rejected[16] = {};
  long long undetected_no_blob = 0;
  long long by_angle_visible[9] = {};
  long long by_angle_detected[9] = {};
  long long by_angle_named[9] = {};
  double naming_ms = 0;  // summed over images
  double tiles_ms = 0;   // of which tile reading (IdentifyStats)
  double pose_ms = 0;    // and the pose stage
  double split_ms = 0;   // and stage 4's fits
  long long seeds = 0;
  std::vector<std::string> wrong_examples;
  std::vector<std::string> missed_examples;

  void Merge(const NamingTally& other, size_t max_examples);
  double RateVisible() const { return visible > 0 ? double(named) / visible : 0.0; }
  double RateDetected() const { return detected > 0 ? double(named) / detected : 0.0; }
};

struct CodesBenchResult {
  long long images = 0;
  double render_ms = 0;  // summed over images
  double detect_ms = 0;  // DetectBlobs, summed over images
  NamingTally with_intrinsics;
  NamingTally without_intrinsics;
};

// Renders, detects and names options.scenes x options.cameras views.
CodesBenchResult EvaluateRenderedNaming(const CodesBenchOptions& options);

// Prints the tables (and a JSON last line with options.json); returns the
// exit code (1 when any name is wrong).
int RunCodesBench(const CodesBenchOptions& options);

// Random poses of the two objects (cube, artefact) in the working volume (that
// of CalibrationMotionOptions), uniform rotations, origins 260 mm apart at
// least: the scenes of bench codes and bench track.
std::vector<Rigid3d> RandomScenePoses(std::mt19937_64& rng);

}  // namespace retrotrack
