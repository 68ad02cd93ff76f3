// `retrotrack bench calibrate`: what issue 13 asks of the network
// calibration's speed, on the simulated cell (modules/sim):
//   1. The whole calibration against detection. The calibration scenario, as
//      `retrotrack simulate --scenario calibration` writes it (the cube moved
//      through the working volume, `frames` frames of 5 MP PNGs from every
//      camera), in a work folder; then on the same images and the same global
//      thread pool: the frame pipeline as `retrotrack detect --object cube`
//      runs it (reading, detection, naming without intrinsics; no log
//      written), and CalibrateSequence as `retrotrack calibrate` runs it (the
//      same pass, the network, renaming and adjusting until the names stop
//      changing). The issue asks for calibrate <= 2x detect. The network
//      against the true one (CompareNetworks over the volume).
//   2. The adjustment alone. AdjustNetwork on the cell's true projections of
//      the cube along the calibration motion (each centre with Gaussian noise
//      of noise_px, its sigma), started from a perturbed network (intrinsics
//      1% and 10 px off, distortion off, cameras but the world's 0.5 deg and
//      5 mm, every frame's cube 0.3 deg and 3 mm); per frame count:
//      observations, Ceres iterations, seconds, and the adjusted network
//      against the truth.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace retrotrack {

struct CalibrateBenchOptions {
  int frames = 120;  // of the whole calibration (1)
  int cameras = 4;
  uint64_t seed = 1;
  std::vector<int> adjust_frames = {30, 60, 120, 240};  // the rows of 2
  double noise_px = 0.02;                               // of 2's centres
  bool whole = true;                                    // run 1 (renders images)
  // Where the simulated dataset goes; empty: a temporary folder, removed.
  std::string work_dir;
  bool json = false;
  bool quiet = false;  // no progress on stderr

  void Check() const;  // OptionError naming the field
};

// Prints the figures (and a JSON last line with options.json); returns 0.
int RunCalibrateBench(const CalibrateBenchOptions& options);

}  // namespace retrotrack
