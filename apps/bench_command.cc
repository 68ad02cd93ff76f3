// retrotrack bench detect|render [--json] ...: benchmarks against peers.
#include <cstdio>
#include <cstring>

#include "apps/command.h"
#include "apps/commands.h"
#include "apps/targets_command.h"
#include "bench/detect_bench.h"
#include "bench/render_bench.h"
#include "bench/tcp_bench.h"

namespace retrotrack {

int RunBench(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 ||
      std::strcmp(argv[1], "-h") == 0) {
    std::fprintf(
        argc < 2 ? stderr : stdout,
        "usage: retrotrack bench <detect|render|tcp|codes> [--json] [options]\n"
        "  detect  detector accuracy (against truth and the Cramér-Rao bound) and "
        "speed,\n"
        "          side by side with OpenCV threshold+connectedComponents and\n"
        "          SimpleBlobDetector and a memory-bandwidth floor\n"
        "  render  images rendered per second per core by the simulator\n"
        "  tcp     Monte Carlo of the TCP methods against noise, cone and frames\n");
    return argc < 2 ? kExitUsage : kExitOk;
  }
  const std::string which = argv[1];
  if (which == "tcp") {
    CLI::App app("Monte Carlo of the TCP methods on simulated probing",
                 "retrotrack bench tcp");
    TcpBenchOptions o;
    AddTcpBenchFlags(&app, &o);
    return RunCommand(app, argc - 1, argv + 1, [&] { return RunTcpBench(o); });
  }
  if (which == "codes") return RunBenchCodes(argc - 1, argv + 1);
  if (which == "detect") {
    CLI::App app("Detector accuracy and speed against OpenCV",
                 "retrotrack bench detect");
    DetectBenchOptions o;
    app.add_option("--accuracy-images", o.accuracy_images)->capture_default_str();
    app.add_option("--speed-images", o.speed_images)->capture_default_str();
    app.add_option("--repeats", o.repeats)->capture_default_str();
    app.add_option("--seed", o.seed)->capture_default_str();
    app.add_flag("--json", o.json, "last line: one JSON object");
    app.add_flag("--verbose", o.verbose, "list the isolated targets retrotrack missed");
    return RunCommand(app, argc - 1, argv + 1, [&] { return RunDetectBench(o); });
  }
  if (which == "render") {
    CLI::App app("Simulator rendering speed", "retrotrack bench render");
    RenderBenchOptions o;
    app.add_option("--images", o.images)->capture_default_str();
    app.add_option("--bits", o.bits)->capture_default_str();
    app.add_flag("--json", o.json, "last line: one JSON object");
    return RunCommand(app, argc - 1, argv + 1, [&] { return RunRenderBench(o); });
  }
  std::fprintf(stderr, "retrotrack bench: unknown benchmark '%s'\n", which.c_str());
  return kExitUsage;
}

}  // namespace retrotrack
