#include "modules/sim/probing.h"

#include <string>

namespace retrotrack {

TrackingNoiseOptions IssueTrackingNoise() {
  TrackingNoiseOptions noise;
  noise.sigma_mm = 0.01;
  noise.sigma_deg = 0.004;
  noise.outlier_fraction = 0.01;
  noise.outlier_mm = 1.5;
  return noise;
}

std::vector<PoseRecord> SimulateProbingLog(const ObjectModel& reference,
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

ContactFrameSet ProbingFrames(const std::vector<PoseRecord>& records,
                              const ObjectModel& reference, const ObjectModel& tool) {
  return ExtractContactFrames(records, "simulated probing", tool.name, reference.name,
                              reference.FindFeature("sphere")->xyz);
}

}  // namespace retrotrack
