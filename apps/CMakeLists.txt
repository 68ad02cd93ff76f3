add_executable(retrotrack
  main.cc
  command.cc
  simulate_command.cc
)
target_link_libraries(retrotrack PRIVATE
  retrotrack_core
  retrotrack_sim
  CLI11::CLI11
)
target_include_directories(retrotrack PRIVATE ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
