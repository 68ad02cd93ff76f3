#include "modules/tcp/tcp_from_pose_log.h"

#include "modules/tcp/contact_frames.h"
#include "modules/tcp/tcp_calibration.h"

namespace retrotrack {

TcpCalibration CalibrateTcpFromPoseLog(std::vector<PoseRecord> log,
                                       const TcpPoseLogInput& input,
                                       const TcpOptions& options) {
  if (input.noise) {
    TrackingNoiseOptions noise = *input.noise;
    noise.outlier_object = input.tool;
    AddTrackingNoise(&log, noise);
  }
  const ContactFrameSet data = ExtractContactFrames(
      log, input.source, input.tool, input.reference, input.sphere_centre_reference);
  return CalibrateTcp(data, options);
}

}  // namespace retrotrack
