// A network in other tools' formats (issue 13's exports). OpenCV: a
// FileStorage file (YAML, or XML/JSON by the file's extension) holding
// `cameras`, a sequence of maps, each with `id`, `image_width`,
// `image_height`, `camera_matrix` (3x3), `distortion_coefficients` (1xN,
// OpenCV's order, N = 5, 8, 12 or 14), and the camera's pose as `R` (3x3) and `T` (3x1,
// mm): x_camera = R x_world + T, as cv::stereoCalibrate's R and T; and `world`.
#pragma once

#include <string>

#include "modules/core/network.h"

namespace retrotrack {

// IoError naming the file when it cannot be written.
void WriteOpenCvNetwork(const std::string& path, const Network& network);

}  // namespace retrotrack
