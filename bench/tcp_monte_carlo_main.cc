// Stand-alone executable of the TCP Monte Carlo (also `retrotrack bench tcp`).
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "bench/tcp_bench.h"

int main(int argc, char** argv) {
  retrotrack::TcpBenchOptions options;
  CLI::App app{"Monte Carlo of the TCP methods on simulated probing",
               "tcp_monte_carlo"};
  retrotrack::AddTcpBenchFlags(&app, &options);
  CLI11_PARSE(app, argc, argv);
  try {
    return retrotrack::RunTcpBench(options);
  } catch (const std::exception& e) {
    std::cerr << "tcp_monte_carlo: " << e.what() << "\n";
    return 1;
  }
}
