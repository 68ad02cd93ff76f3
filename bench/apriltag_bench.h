// `retrotrack bench apriltag DATASET --object ... [--network NET]`: the cost
// of reading AprilTag tiles on a dataset's images (issue 17), side by side
// with libapriltag on the whole image: per image, the detection (blobs, the
// rejected ones kept as naming has them), AprilTileReader at the blobs,
// naming's whole AprilTag stage (the reader, then libapriltag in crops
// about film blobs no reading covers), and libapriltag at decimation 2 and
// 1; the tags each reads, and the ratios.
#pragma once

#include <string>
#include <vector>

namespace retrotrack {

struct AprilTagBenchOptions {
  std::string dataset;
  std::vector<std::string> objects;
  int max_images = 40;      // the first ones of the dataset, camera by camera
  int repeats = 3;          // timings per image, the median kept
  bool whole_image = true;  // libapriltag too
  bool json = false;
  void Check() const;
};

int RunAprilTagBench(const AprilTagBenchOptions& options);

}  // namespace retrotrack
