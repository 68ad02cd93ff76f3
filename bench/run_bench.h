// `retrotrack bench run`: what issue 14 asks of the whole chain's speed. A
// probing run of the simulated cell (as `retrotrack simulate --scenario tcp`
// writes it: 5 MP PNGs from every camera) in a work folder; then on the
// same images with the same global thread pool, each timed on its own:
//   decode   every image read (ReadImage: libpng) and nothing else: the floor;
//   detect   the frame pipeline as `retrotrack detect --object ... --network`
//            runs it (read, detect, name; no log written);
//   run      the chain of `retrotrack run` (modules/run: the same pass,
//            tracking, the pose log written, the TCP solved and written).
// Images per second of each, and the ratios run/detect (the issue asks for
// at most 1.35) and run/decode. The network is the simulator's true one: the
// speed does not depend on it, and calibrating is `bench calibrate`'s.
#pragma once

#include <cstdint>
#include <string>

namespace retrotrack {

struct RunBenchOptions {
  int frames_per_direction = 5;
  int positions = 2;
  int repeats = 1;
  int cameras = 4;
  uint64_t seed = 1;
  int trials = 2;  // each stage timed this many times, the fastest kept
  // Where the simulated dataset goes; empty: a temporary folder, removed.
  std::string work_dir;
  bool json = false;
  bool quiet = false;

  void Check() const;  // OptionError naming the field
};

// Prints the table (and, with json, one JSON object as the last line).
// Returns 0, or 1 when the run's TCP could not be solved.
int RunRunBench(const RunBenchOptions& options);

}  // namespace retrotrack
