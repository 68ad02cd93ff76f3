// Tracking noise for simulated pose logs: what an optical tracker adds to the
// true poses (Gaussian position and orientation noise, and a fraction of
// gross errors), so that tests, the Monte Carlo bench and what-if studies of
// a recording see the errors the TCP solvers must cope with.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "modules/core/pose_log.h"

namespace retrotrack {

struct TrackingNoiseOptions {
  double sigma_mm = 0.01;         // per axis, 1-sigma, on the object origin
  double sigma_deg = 0.004;       // per axis, 1-sigma, rotation about the origin
  double outlier_fraction = 0.0;  // of the rows of `outlier_object`
  double outlier_mm = 1.5;        // length of a gross error (random direction)
  std::string outlier_object;     // empty: any object
  uint64_t seed = 1;

  void Check() const;  // throws OptionError naming the field
};

// Perturbs the ok rows in place, T_world_object <- T_world_object * dT with
// a small random rotation about the object origin and a translation offset.
// Deterministic for a seed.
void AddTrackingNoise(std::vector<PoseRecord>* records,
                      const TrackingNoiseOptions& options);

}  // namespace retrotrack
