# A dataset's frames: read, detect, name, per camera, on one thread pool.
retrotrack_add_library(retrotrack_pipeline
  SRCS
    frame_pipeline.cc
  DEPS
    retrotrack_core
    retrotrack_image
    retrotrack_detect
    retrotrack_naming
)
