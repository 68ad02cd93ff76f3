// Random fields of disc targets in front of one camera, for detector tests and
// benchmarks: targets spread over the image, facing the camera within a tilt,
// sized to a range of image diameters, a fraction of them in near pairs.
#pragma once

#include <cstdint>

#include "modules/core/camera.h"
#include "modules/core/object.h"

namespace retrotrack {

struct TargetFieldOptions {
  int targets = 50;
  double min_diameter_px = 5.0;
  double max_diameter_px = 15.0;
  double min_distance_mm = 2000.0;
  double max_distance_mm = 3000.0;
  double max_tilt_deg = 60.0;
  // Fraction of targets placed as a near neighbour of another (1.3 to 2.5
  // diameters apart, centre to centre).
  double neighbour_fraction = 0.2;
  // Targets keep this far from the image border (px).
  double border_px = 12.0;
  uint64_t seed = 1;
};

// The object's frame is the camera frame (render with identity poses).
// Isolated targets are at least 4 diameters from each other.
ObjectModel MakeTargetField(const Camera& camera, const TargetFieldOptions& options);

}  // namespace retrotrack
