// retrotrack: one binary, subcommands per spec section 9.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <glog/logging.h>

#include "apps/command.h"
#include "apps/commands.h"
#include "apps/targets_command.h"
#include "apps/tcp_command.h"
#include "modules/core/provenance.h"
#include "modules/core/suggest.h"
#include "retrotrack/version.h"

namespace {

struct Subcommand {
  const char* name;
  int (*run)(int, char**);
  const char* help;
};

const std::vector<Subcommand>& Subcommands() {
  static const std::vector<Subcommand> commands = {
      {"simulate", &retrotrack::RunSimulate,
       "simulate the robot cell: a dataset with images and truth.json"},
      {"detect", &retrotrack::RunDetect,
       "detect and name targets in every image of a dataset: a detections log"},
      {"calibrate", &retrotrack::RunCalibrate,
       "calibrate the camera network from images of known objects: a network file"},
      {"track", &retrotrack::RunTrack,
       "the 6-DoF pose of every object in every frame from all cameras: a pose log"},
      {"tcp", &retrotrack::RunTcp, "TCP of a tool from a pose log (spec section 8)"},
      {"run", &retrotrack::RunRun,
       "the whole chain: images -> poses -> TCP, with an HTML report"},
      {"targets", &retrotrack::RunTargets,
       "printable SVG sheets of coded tiles; design new dot4 tiles"},
      {"bench", &retrotrack::RunBench,
       "benchmarks against peers: detect, render, codes, track, tcp, calibrate, run"},
  };
  return commands;
}

void PrintUsage(std::FILE* out) {
  std::fprintf(
      out,
      "retrotrack %s: photogrammetry of retro-reflective targets\n\n"
      "usage: retrotrack <command> [options]   (retrotrack <command> --help)\n\n"
      "commands:\n",
      RETROTRACK_VERSION);
  for (const auto& c : Subcommands()) std::fprintf(out, "  %-10s %s\n", c.name, c.help);
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres logs through glog, raw, on stderr: a step its linear solver failed
  // and retried, a rank-deficient Jacobian that the covariance code handles.
  // Those are its internals; the commands report the outcome (convergence,
  // residuals, what could not be estimated) in their own lines. Only a fatal
  // error, a bug, still prints.
  FLAGS_minloglevel = google::GLOG_FATAL;
  retrotrack::SetProgram(RETROTRACK_VERSION, argc, argv);
  if (argc < 2) {
    PrintUsage(stderr);
    return retrotrack::kExitUsage;
  }
  const std::string command = argv[1];
  if (command == "--help" || command == "-h" || command == "help") {
    PrintUsage(stdout);
    return retrotrack::kExitOk;
  }
  if (command == "--version") {
    std::printf("retrotrack %s\n", RETROTRACK_VERSION);
    return retrotrack::kExitOk;
  }
  for (const auto& c : Subcommands()) {
    if (command == c.name) return c.run(argc - 1, argv + 1);
  }
  std::vector<std::string> names;
  for (const auto& c : Subcommands()) names.push_back(c.name);
  std::fprintf(stderr, "retrotrack: unknown command '%s'%s\n", command.c_str(),
               retrotrack::DidYouMean(command, names).c_str());
  PrintUsage(stderr);
  return retrotrack::kExitUsage;
}
