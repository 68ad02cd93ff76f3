# Coded tiles: dot4 decoding, AprilTag tiles, the code book, printable sheets.
retrotrack_add_library(retrotrack_codes
  SRCS
    dot4.cc
    codebook.cc
    dot4_decode.cc
    apriltag_tile.cc
    sheets.cc
  DEPS
    retrotrack_core
    retrotrack_image
    retrotrack_detect
)
# libapriltag's headers include each other as "common/...": its CMake
# config puts include/apriltag on the path. Private: no AprilTag header
# reaches a public one (apriltag_tile.h keeps it behind a pimpl).
target_link_libraries(retrotrack_codes PRIVATE apriltag::apriltag)
