// A small camera for the detector's tests: 400 x 300 px, a long lens, mild
// distortion and a principal point off the pixel grid.
#pragma once

#include "modules/core/camera.h"

namespace retrotrack {
namespace testing_detect {

inline Camera SmallCamera(int width = 400, int height = 300) {
  Camera c;
  c.id = "cam";
  c.width = width;
  c.height = height;
  c.fx = c.fy = 3478.0;
  c.cx = width / 2.0 + 0.37;
  c.cy = height / 2.0 - 0.21;
  c.distortion = {-0.09, 0.1, 1e-4, -1e-4, -0.02};
  return c;
}

}  // namespace testing_detect
}  // namespace retrotrack
