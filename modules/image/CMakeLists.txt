retrotrack_add_library(retrotrack_image
  SRCS
    image.cc
  DEPS
    retrotrack_core
    OpenImageIO::OpenImageIO
)
