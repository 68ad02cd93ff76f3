// `retrotrack bench tcp`: the Monte Carlo of the TCP methods on simulated
// probing (bench/tcp_monte_carlo.cc): TCP error against pose noise, cone
// angle and frame count for every method, printed as a Markdown table.
#pragma once

#include <string>

namespace CLI {
class App;
}

namespace retrotrack {

struct TcpBenchOptions {
  int trials = 200;  // per scenario
  // Folder with cube.json and artefact.json; empty: the source tree's calib/.
  std::string calib_dir;
};

// The flags of the bench (--trials, --calib), for `retrotrack bench tcp` and
// the stand-alone tcp_monte_carlo.
void AddTcpBenchFlags(CLI::App* app, TcpBenchOptions* options);

// Prints the table and the time taken; returns 0.
int RunTcpBench(const TcpBenchOptions& options);

}  // namespace retrotrack
