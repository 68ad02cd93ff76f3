# retrotrack_cli: the exit-code and progress plumbing every subcommand uses.
retrotrack_add_library(retrotrack_cli
  SRCS command.cc
  DEPS CLI11::CLI11 retrotrack_core)

# One file per subcommand (COLMAP style), in a library so tests can call the
# RunX(argc, argv) functions directly.
retrotrack_add_library(retrotrack_commands
  SRCS
    bench_command.cc
    calibrate_command.cc
    detect_command.cc
    run_command.cc
    simulate_command.cc
    targets_command.cc
    tcp_command.cc
    track_command.cc
  DEPS
    retrotrack_cli
    retrotrack_bench
    retrotrack_codes
    retrotrack_pipeline
    retrotrack_detect
    retrotrack_sim
    retrotrack_tcp
    retrotrack_track
    retrotrack_bundle
    retrotrack_run
    retrotrack_tcp_bench
)

add_executable(retrotrack main.cc)
target_link_libraries(retrotrack PRIVATE retrotrack_commands)

# `cmake --install build [--prefix DIR]`: the binary into DIR/bin, the
# project's object files and the formats page beside it (README, "Install").
include(GNUInstallDirs)
install(TARGETS retrotrack RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES
  ${PROJECT_SOURCE_DIR}/calib/cube.json
  ${PROJECT_SOURCE_DIR}/calib/artefact.json
  DESTINATION ${CMAKE_INSTALL_DATADIR}/retrotrack/calib)
install(FILES ${PROJECT_SOURCE_DIR}/docs/FORMATS.md
  DESTINATION ${CMAKE_INSTALL_DOCDIR})
