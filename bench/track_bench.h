// `retrotrack bench track`: what issue 12 asks of tracking, measured side by
// side in one run on the simulated cell (modules/sim: the cube and the
// artefact at random poses in the working volume, rendered by every camera
// with glints and noise, the true network):
//   1. Cost. Per frame set, on one thread: detection and naming (DetectBlobs
//      and TargetIdentifier per image, the calls of the frame pipeline)
//      against FrameTracker::Track; the issue asks for at most 20%.
//   2. Speed from a detections log. The rendered frame sets' detections, as
//      `retrotrack detect --object` writes them (accepted and deblended blobs,
//      named and unnamed, one log per node), cycled to log_frames frames;
//      DetectionsFrameReader and FrameTracker on one thread, split into
//      indexing, reading and tracking, and TrackSequence::RunDetections on
//      the pool. The issue asks for 500 frame sets/s on one core.
//   3. Memory. `retrotrack track DATASET --detections ...` run as a child
//      process (posix_spawn of the executable) on a short_frames and a
//      log_frames dataset (dataset.json only: the log path reads no image),
//      the children's peak resident set (wait4), also above that of the bare
//      executable (`--version`: its shared libraries are most of it). The
//      issue asks that 2,000 frames take at most 10% more than 100.
//   4. Accuracy against the truth, against two peers: a simple joint fit
//      (FrameTracker made unweighted least squares over all cameras on the
//      names as given: no rejection, no names across cameras) and OpenCV's
//      single best camera (cv::solvePnP SOLVEPNP_ITERATIVE with the camera's
//      distortion, on the camera with the most names). RMS translation and
//      rotation errors over the poses all three give, their ratios, and this
//      tracker's error over its own sigma_t_mm / sigma_r_deg.
#pragma once

#include <cstdint>
#include <string>

namespace retrotrack {

struct TrackBenchOptions {
  int frames = 100;  // rendered frame sets, each seen by every camera
  int cameras = 5;
  uint64_t seed = 1;
  int log_frames = 2000;   // frames of the detections log (2 and 3)
  int short_frames = 100;  // the short sequence of 3
  bool memory = true;      // run 3 (child processes)
  // The executable whose `track` command 3 runs.
  std::string executable = "/proc/self/exe";
  // Where the logs, datasets and pose logs go; empty: a temporary folder,
  // removed afterwards.
  std::string work_dir;
  bool json = false;

  void Check() const;  // OptionError naming the field
};

// Prints the figures (and a JSON last line with options.json); returns 0,
// or 1 when a child `retrotrack track` fails.
int RunTrackBench(const TrackBenchOptions& options);

}  // namespace retrotrack
