// Simulated probing pose logs for the TCP tests and the Monte Carlo bench:
// the paper's protocol from modules/sim (MakeTcpMotion) written as pose-log
// records of the reference and the tool, with tracking noise added
// (modules/tcp/tracking_noise.h), gross errors on the tool only.
#pragma once

#include <string>
#include <vector>

#include "modules/core/object.h"
#include "modules/core/pose_log.h"
#include "modules/sim/motion.h"
#include "modules/tcp/contact_frames.h"
#include "modules/tcp/tracking_noise.h"

namespace retrotrack {

inline std::vector<PoseRecord> SimulateProbingLog(const ObjectModel& reference,
                                                  const ObjectModel& tool,
                                                  const TcpMotionOptions& motion,
                                                  TrackingNoiseOptions noise) {
  std::vector<PoseRecord> records;
  for (const SimFrame& f : MakeTcpMotion(reference, tool, motion)) {
    for (const std::string& name : {reference.name, tool.name}) {
      PoseRecord r;
      r.frame = f.info.frame;
      r.time = f.info.time;
      r.object = name;
      r.T_world_object = f.T_world_object.at(name);
      r.tags = f.info.tags;
      records.push_back(std::move(r));
    }
  }
  noise.outlier_object = tool.name;
  AddTrackingNoise(&records, noise);
  return records;
}

inline ContactFrameSet ProbingFrames(const std::vector<PoseRecord>& records,
                                     const ObjectModel& reference,
                                     const ObjectModel& tool) {
  return ExtractContactFrames(records, "simulated probing", tool.name, reference.name,
                              reference.FindFeature("sphere")->xyz);
}

}  // namespace retrotrack
