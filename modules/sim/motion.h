// Motions of the simulated cell, after the protocol of Xue, Martin, Southon
// and Yu: the TCP cube on a tripod at a first position and a second one
// farther from the volume centre; the tool's spike touching the cube's ruby
// sphere from eight of nine directions (direction 1 from the top, the one
// pointing away from the robot out of reach), a number of frames per
// direction at 3 Hz with the robot still (micron vibration, contacts a few
// microns apart); the whole sequence repeated. The tool's orientation relative
// to the contact normal changes between directions, so the contact normal
// sweeps a cone in the tool frame (the condition for fitting a sphere).
//
// The calibration motion moves the cube alone through the working volume at
// varied orientations.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/dataset.h"
#include "modules/core/object.h"
#include "modules/core/rigid.h"

namespace retrotrack {

struct SimFrame {
  FrameInfo info;                                 // frame, time, tags
  std::map<std::string, Rigid3d> T_world_object;  // objects present
};

struct TcpMotionOptions {
  int frames_per_direction = 5;  // 45 gives the paper's count
  int positions = 2;
  int repeats = 3;
  uint64_t seed = 1;
  Eigen::Vector3d volume_centre_mm = Eigen::Vector3d(900, 0, 600);
  double frame_rate_hz = 3.0;
  // Tilt of the spike axis away from the contact normal, drawn per direction
  // in this range (degrees), with a random azimuth and roll.
  double min_tilt_deg = 15.0;
  double max_tilt_deg = 40.0;
  double vibration_mm = 0.001;       // robot standing still, 1-sigma
  double vibration_deg = 0.00005;    //
  double contact_jitter_mm = 0.002;  // contact point variation per frame
  double repeatability_mm = 0.015;   // robot repeatability between repeats

  void Check() const;  // throws OptionError naming the field out of range
};

// `tool` must have the feature `tcp`, `reference` the feature `sphere` with a
// radius. Object names come from the object models.
std::vector<SimFrame> MakeTcpMotion(const ObjectModel& reference,
                                    const ObjectModel& tool,
                                    const TcpMotionOptions& options);

struct CalibrationMotionOptions {
  int frames = 120;
  uint64_t seed = 1;
  Eigen::Vector3d volume_centre_mm = Eigen::Vector3d(900, 0, 600);
  Eigen::Vector3d half_extent_mm = Eigen::Vector3d(550, 550, 350);
  double max_tilt_deg = 60.0;  // of the cube's top from vertical
  double frame_rate_hz = 3.0;

  void Check() const;
};

std::vector<SimFrame> MakeCalibrationMotion(const ObjectModel& object,
                                            const CalibrationMotionOptions& options);

// The contact normals (unit, reference frame) of the nine directions of the
// protocol: 1 from the top, 2..9 around at 40 degrees elevation.
std::vector<Eigen::Vector3d> ProbingDirections();

}  // namespace retrotrack
