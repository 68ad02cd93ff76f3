# Benchmarks: long measurements behind `retrotrack bench ...`, not tests.
retrotrack_add_library(retrotrack_bench
  SRCS
    detect_bench.cc
    render_bench.cc
    opencv_peers.cc
    codes_bench.cc
    apriltag_bench.cc
    track_bench.cc
    calibrate_bench.cc
    run_bench.cc
    work_dir.cc
  DEPS
    retrotrack_run
    retrotrack_bundle
    retrotrack_track
    retrotrack_pipeline
    retrotrack_naming
    retrotrack_detect
    retrotrack_sim
    opencv_core
    opencv_imgproc
    opencv_features2d
    opencv_calib3d
)

include(${PROJECT_SOURCE_DIR}/bench/tcp_bench.cmake)
