# Frames of a known object -> network: initialisation, Ceres adjustment, check.
retrotrack_add_library(retrotrack_bundle
  SRCS
    adjust.cc
    calibrate.cc
    calibrate_sequence.cc
    camera_graph.cc
    compare.cc
    camera_init.cc
    reprojection.cc
  DEPS
    retrotrack_core
    retrotrack_pose
    retrotrack_naming
    retrotrack_pipeline
    Ceres::ceres
)
