# Naming: tile readings and poses -> every target's name in an image.
retrotrack_add_library(retrotrack_naming
  SRCS
    focal_search.cc
    identify.cc
    matching.cc
    object_namer.cc
    split_images.cc
  DEPS
    retrotrack_core
    retrotrack_image
    retrotrack_detect
    retrotrack_codes
    retrotrack_pose
)
