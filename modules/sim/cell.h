// The simulated robot cell: a FANUC-sized robot (reach about 1.8 m) at the
// world origin, z up, and a ring of camera nodes around the working volume,
// all looking at its centre. World frame: robot base, x towards the volume
// centre, z up, mm.
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "modules/core/network.h"

namespace retrotrack {

struct CellOptions {
  int num_cameras = 4;
  uint64_t seed = 1;
  // Working volume centre in world (mm) and the nodes' ring around it.
  Eigen::Vector3d volume_centre_mm = Eigen::Vector3d(900, 0, 600);
  double ring_radius_mm = 2000;
  double camera_height_mm = 2300;  // above the floor (world z)
  // 5 MP machine-vision camera: 2448 x 2048, 3.45 um pixels, 12 mm lens.
  int width = 2448;
  int height = 2048;
  double pixel_um = 3.45;
  double focal_mm = 12.0;

  void Check() const;  // throws OptionError naming the field out of range
};

// Nodes spread evenly on the ring (the first at 45 degrees, so four nodes sit
// at the corners), each with its own intrinsics and distortion drawn around
// the nominal lens, looking at the volume centre with image "up" towards
// world +z.
Network MakeCell(const CellOptions& options);

// T_camera_world of a camera at `centre` looking at `target` with world +z up
// in the image.
Rigid3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target);

}  // namespace retrotrack
