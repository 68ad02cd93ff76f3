retrotrack_add_library(retrotrack_codes
  SRCS
    dot4.cc
  DEPS
    retrotrack_core
)
