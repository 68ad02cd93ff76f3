// `retrotrack bench detect`: accuracy and speed of the detector against
// OpenCV-only peers, side by side in one run, on images rendered in memory.
#pragma once

#include <cstdint>

namespace retrotrack {

struct DetectBenchOptions {
  int accuracy_images = 16;  // 5 MP renders with truth, for accuracy
  int speed_images = 6;      // 5 MP renders for timing
  int repeats = 5;           // timing repeats per image (median taken)
  uint64_t seed = 1;
  bool json = false;
  bool verbose = false;  // list the isolated targets retrotrack missed
};

// Prints the tables; the last line is one JSON object when options.json.
// Returns 0.
int RunDetectBench(const DetectBenchOptions& options);

}  // namespace retrotrack
