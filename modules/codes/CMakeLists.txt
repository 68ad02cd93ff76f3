find_library(APRILTAG_LIB apriltag REQUIRED)
set(APRILTAG_INCLUDE_DIR /usr/include/apriltag)

retrotrack_add_library(retrotrack_codes
  SRCS
    dot4.cc
    codebook.cc
    dot4_decode.cc
    apriltag_tile.cc
    identify.cc
    sheets.cc
  DEPS
    retrotrack_core
    retrotrack_image
    retrotrack_detect
    opencv_core
    opencv_calib3d
    ${APRILTAG_LIB}
)
# libapriltag's headers include each other as "common/..." from its folder.
target_include_directories(retrotrack_codes PRIVATE ${APRILTAG_INCLUDE_DIR})
