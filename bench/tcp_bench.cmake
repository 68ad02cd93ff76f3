# The TCP Monte Carlo (bench/tcp_monte_carlo.cc): include() from
# bench/CMakeLists.txt or the top level. retrotrack_tcp_bench holds
# RunBenchTcp for the `retrotrack bench tcp` hook (it calls RunCommand of
# apps/command.cc, which the retrotrack binary has); tcp_monte_carlo is the
# stand-alone executable.
retrotrack_add_library(retrotrack_tcp_bench
  SRCS ${PROJECT_SOURCE_DIR}/bench/tcp_monte_carlo.cc
  DEPS retrotrack_tcp retrotrack_sim retrotrack_cli)
target_compile_definitions(retrotrack_tcp_bench PRIVATE
  RETROTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(tcp_monte_carlo ${PROJECT_SOURCE_DIR}/bench/tcp_monte_carlo_main.cc)
target_include_directories(tcp_monte_carlo PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(tcp_monte_carlo PRIVATE retrotrack_tcp_bench)
