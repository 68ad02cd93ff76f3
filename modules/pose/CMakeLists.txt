# A constellation's pose from one or many cameras, and the images it predicts.
retrotrack_add_library(retrotrack_pose
  SRCS
    ceres_refine.cc
    planar.cc
    predict.cc
    refine.cc
  DEPS
    retrotrack_core
    opencv_core
    opencv_calib3d
    Ceres::ceres
)
