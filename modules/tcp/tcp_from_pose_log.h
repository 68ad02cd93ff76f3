// A pose log to a TCP calibration: what `retrotrack tcp` computes and the
// Monte Carlo bench repeats. The log (with tracking noise added first, for
// what-if studies) gives the relative transforms of the tool to the
// reference's sphere (contact_frames.h), from which CalibrateTcp solves every
// method (tcp_calibration.h).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/pose_log.h"
#include "modules/tcp/tcp_options.h"
#include "modules/tcp/tcp_solution.h"
#include "modules/tcp/tracking_noise.h"

namespace retrotrack {

struct TcpPoseLogInput {
  std::string source;     // the pose log's name, for messages
  std::string tool;       // the tool object in the log
  std::string reference;  // the object carrying the sphere; empty: none
  // The sphere's centre in the reference object's frame (its `sphere`
  // feature); ignored without a reference.
  Eigen::Vector3d sphere_centre_reference = Eigen::Vector3d::Zero();
  // Added to the log first (gross errors on the tool's rows only), as an
  // optical tracker with this noise would have recorded the poses.
  std::optional<TrackingNoiseOptions> noise;
};

// Throws OptionError for options out of range and InputError (naming the
// log) when the objects are missing or the TCP cannot be determined.
TcpCalibration CalibrateTcpFromPoseLog(std::vector<PoseRecord> log,
                                       const TcpPoseLogInput& input,
                                       const TcpOptions& options);

}  // namespace retrotrack
