retrotrack_add_library(retrotrack_detect
  SRCS
    detect.cc
    background.cc
    label.cc
    centre.cc
    shape_tests.cc
    ellipse_fit.cc
    deblend.cc
  DEPS
    retrotrack_core
    retrotrack_image
)
# The scan is written for SSE2 (the x86-64 baseline); -O3 lets GCC vectorise
# the remaining loops.
set_source_files_properties(detect.cc background.cc label.cc centre.cc shape_tests.cc
  ellipse_fit.cc deblend.cc PROPERTIES COMPILE_OPTIONS "-O3")
