// How well one network stands in for another, as a user measures with it:
// points over the working volume that every camera sees, projected through
// the reference network and triangulated through the other (linear, from the
// undistorted rays), then aligned rigidly to where they are (no scale). The
// RMS distance left, the scale the alignment would still want (ppm), and the
// RMS error of the distances between points.
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "modules/core/network.h"

namespace retrotrack {

struct NetworkComparison {
  int points = 0;
  double rms_mm = 0;           // after a rigid alignment
  double scale_ppm = 0;        // the alignment's best scale, minus one
  double distance_rms_mm = 0;  // of |p_i - p_j| over pairs, against the truth
};

// Points uniform in the box centre +- half (the reference network's world);
// cameras matched by id (InputError for one the other lacks).
NetworkComparison CompareNetworks(const Network& reference, const Network& estimate,
                                  const Eigen::Vector3d& centre,
                                  const Eigen::Vector3d& half, int points = 300,
                                  uint64_t seed = 1);

}  // namespace retrotrack
