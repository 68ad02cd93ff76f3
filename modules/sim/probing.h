// Simulated probing pose logs for the TCP tests and the Monte Carlo bench:
// the paper's protocol (MakeTcpMotion, motion.h) written as pose-log records
// of the reference and the tool, with tracking noise added
// (modules/tcp/tracking_noise.h), gross errors on the tool only.
#pragma once

#include <vector>

#include "modules/core/object.h"
#include "modules/core/pose_log.h"
#include "modules/sim/motion.h"
#include "modules/tcp/contact_frames.h"
#include "modules/tcp/tracking_noise.h"

namespace retrotrack {

// The tracking noise of the TCP issue's baseline: 0.01 mm and 0.004 deg per
// axis on every pose, 1% of the tool's poses off by 1.5 mm.
TrackingNoiseOptions IssueTrackingNoise();

// One record per object and frame, in frame order (reference first).
std::vector<PoseRecord> SimulateProbingLog(const ObjectModel& reference,
                                           const ObjectModel& tool,
                                           const TcpMotionOptions& motion,
                                           TrackingNoiseOptions noise);

// The relative transforms of a simulated log (source "simulated probing"),
// about the reference's `sphere` feature.
ContactFrameSet ProbingFrames(const std::vector<PoseRecord>& records,
                              const ObjectModel& reference, const ObjectModel& tool);

}  // namespace retrotrack
