# The TCP Monte Carlo (bench/tcp_monte_carlo.cc): include() from
# bench/CMakeLists.txt or the top level. retrotrack_tcp_bench holds
# RunTcpBench (bench/tcp_bench.h), which `retrotrack bench tcp`
# (apps/bench_command.cc) calls; tcp_monte_carlo is the stand-alone
# executable. Neither depends on apps/.
retrotrack_add_library(retrotrack_tcp_bench
  SRCS ${PROJECT_SOURCE_DIR}/bench/tcp_monte_carlo.cc
  DEPS retrotrack_core retrotrack_sim retrotrack_sim_probing retrotrack_tcp
       CLI11::CLI11)
target_compile_definitions(retrotrack_tcp_bench PRIVATE
  RETROTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(tcp_monte_carlo ${PROJECT_SOURCE_DIR}/bench/tcp_monte_carlo_main.cc)
target_include_directories(tcp_monte_carlo PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(tcp_monte_carlo PRIVATE retrotrack_tcp_bench)
