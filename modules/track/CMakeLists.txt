# A frame's named images -> each object's pose across cameras -> pose log
# rows; a dataset tracked from its images or from the nodes' detections logs.
retrotrack_add_library(retrotrack_track
  SRCS
    frame_tracker.cc
    track_sequence.cc
  DEPS
    retrotrack_core
    retrotrack_pose
    retrotrack_pipeline
    opencv_core
    opencv_calib3d
)
