// retrotrack bench detect|render|tcp|codes|track|calibrate [--json] ...:
// benchmarks against peers.
#include <cstdio>
#include <cstring>

#include "apps/command.h"
#include "apps/commands.h"
#include "bench/apriltag_bench.h"
#include "bench/calibrate_bench.h"
#include "bench/codes_bench.h"
#include "bench/detect_bench.h"
#include "bench/render_bench.h"
#include "bench/run_bench.h"
#include "bench/tcp_bench.h"
#include "bench/track_bench.h"
#include "modules/core/errors.h"
#include "modules/core/suggest.h"
#include "modules/core/thread_pool.h"

namespace retrotrack {

namespace {

// retrotrack bench codes: naming on rendered views (bench/codes_bench.h);
// argv[0] is "codes". Exit code 1 when any name is wrong.
int RunBenchCodes(int argc, char** argv) {
  CLI::App app(
      "Target naming on rendered views: named rate over visible and detected targets, "
      "wrong names, rate against viewing angle, naming time against detection time",
      "retrotrack bench codes");
  CodesBenchOptions o;
  bool intrinsics_only = false;
  app.add_option("--scenes", o.scenes, "random scenes, each seen by every camera")
      ->capture_default_str();
  app.add_option("--cameras", o.cameras, "cameras of the cell")->capture_default_str();
  app.add_option("--seed", o.seed, "random seed of the scenes")->capture_default_str();
  int threads = 0;
  app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_option("--streams", o.streams,
                 "independent scene streams (the figures depend on it, not on threads)")
      ->capture_default_str();
  app.add_flag("--intrinsics-only", intrinsics_only, "skip naming without intrinsics");
  app.add_option("--missed", o.print_missed,
                 "print this many detected but unnamed targets")
      ->capture_default_str();
  app.add_option("--dump", o.dump_scene, "print truth, blobs and names of this scene");
  app.add_flag("--json", o.json, "last line: one JSON object");
  SetHelpFooter(app, {"retrotrack bench codes --scenes 20 --json"});
  return RunCommand(app, argc, argv, [&] {
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    SetGlobalThreadCount(threads);
    o.without_intrinsics = !intrinsics_only;
    return RunCodesBench(o);
  });
}

// retrotrack bench track: issue 12's tracking figures (bench/track_bench.h);
// argv[0] is "track".
int RunBenchTrack(int argc, char** argv) {
  CLI::App app(
      "Tracking on simulated frame sets: its cost against detection and naming, frame "
      "sets/s from a detections log, peak memory of a long sequence against a short "
      "one, accuracy against a simple joint fit and OpenCV's best single camera",
      "retrotrack bench track");
  TrackBenchOptions o;
  app.add_option("--frames", o.frames, "rendered frame sets, each seen by every camera")
      ->capture_default_str();
  app.add_option("--cameras", o.cameras, "cameras of the cell")->capture_default_str();
  app.add_option("--seed", o.seed, "random seed of the scenes")->capture_default_str();
  int threads = 0;
  app.add_option("--threads", threads,
                 "worker threads for rendering and TrackSequence (0: all cores); the "
                 "timed stages run on one")
      ->capture_default_str();
  app.add_option("--log-frames", o.log_frames,
                 "frames of the detections log (the frame sets cycled) and of the long "
                 "sequence")
      ->capture_default_str();
  app.add_option("--short-frames", o.short_frames, "frames of the short sequence")
      ->capture_default_str();
  app.add_flag("!--no-memory", o.memory,
               "skip the peak-memory runs of `retrotrack track` as child processes");
  app.add_option("--work-dir", o.work_dir,
                 "keep the logs, datasets and pose logs here (default: a temporary "
                 "folder, removed)");
  app.add_flag("--json", o.json, "last line: one JSON object");
  SetHelpFooter(app, {"retrotrack bench track --frames 20 --json"});
  return RunCommand(app, argc, argv, [&] {
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    SetGlobalThreadCount(threads);
    return RunTrackBench(o);
  });
}

// retrotrack bench calibrate: issue 13's calibration figures
// (bench/calibrate_bench.h); argv[0] is "calibrate".
int RunBenchCalibrate(int argc, char** argv) {
  CLI::App app(
      "Network calibration on the simulated cell: the whole calibration of the "
      "calibration scenario against detection of the same images, and the adjustment "
      "alone against the number of frames",
      "retrotrack bench calibrate");
  CalibrateBenchOptions o;
  bool adjust_only = false;
  app.add_option("--frames", o.frames, "frames of the whole calibration")
      ->capture_default_str();
  app.add_option("--cameras", o.cameras, "cameras of the cell")->capture_default_str();
  app.add_option("--seed", o.seed, "random seed of the scenes")->capture_default_str();
  app.add_option("--adjust-frames", o.adjust_frames,
                 "frame counts of the adjustment-alone table")
      ->capture_default_str();
  app.add_option("--noise", o.noise_px,
                 "centre noise of the adjustment-alone table, px")
      ->capture_default_str();
  int threads = 0;
  app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_flag("--adjust-only", adjust_only,
               "skip the whole calibration (no images rendered)");
  app.add_option("--work-dir", o.work_dir,
                 "keep the simulated dataset here (default: a temporary folder, "
                 "removed)");
  app.add_flag("--json", o.json, "last line: one JSON object");
  app.add_flag("--quiet", o.quiet, "no progress on stderr (the results still print)");
  SetHelpFooter(app, {"retrotrack bench calibrate --adjust-only --json"});
  return RunCommand(app, argc, argv, [&] {
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    SetGlobalThreadCount(threads);
    o.whole = !adjust_only;
    return RunCalibrateBench(o);
  });
}

// retrotrack bench run: issue 14's speed of the whole chain
// (bench/run_bench.h); argv[0] is "run".
int RunBenchRun(int argc, char** argv) {
  CLI::App app(
      "The whole chain of `retrotrack run` on a simulated probing run: images per "
      "second against `detect` and against decoding the same images, same threads",
      "retrotrack bench run");
  RunBenchOptions o;
  app.add_option("--frames-per-direction", o.frames_per_direction,
                 "frames per probing direction of the simulated run")
      ->capture_default_str();
  app.add_option("--positions", o.positions, "cube positions")->capture_default_str();
  app.add_option("--repeats", o.repeats, "repeats of each position")
      ->capture_default_str();
  app.add_option("--cameras", o.cameras, "cameras of the cell")->capture_default_str();
  app.add_option("--seed", o.seed, "random seed of the scenes")->capture_default_str();
  app.add_option("--trials", o.trials, "timings per stage, the fastest kept")
      ->capture_default_str();
  int threads = 0;
  app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_option("--work-dir", o.work_dir,
                 "keep the simulated dataset here (default: a temporary folder, "
                 "removed)");
  app.add_flag("--json", o.json, "last line: one JSON object");
  app.add_flag("--quiet", o.quiet, "no progress on stderr (the results still print)");
  SetHelpFooter(app, {"retrotrack bench run --json"});
  return RunCommand(app, argc, argv, [&] {
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    SetGlobalThreadCount(threads);
    return RunRunBench(o);
  });
}

}  // namespace

int RunBench(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 ||
      std::strcmp(argv[1], "-h") == 0) {
    std::fprintf(
        argc < 2 ? stderr : stdout,
        "usage: retrotrack bench "
        "<detect|render|tcp|codes|apriltag|track|calibrate|run> "
        "[--json] "
        "[options]\n"
        "  detect  detector accuracy (against truth and the Cramér-Rao bound) and "
        "speed,\n"
        "          side by side with OpenCV threshold+connectedComponents and\n"
        "          SimpleBlobDetector and a memory-bandwidth floor\n"
        "  render  images rendered per second per core by the simulator\n"
        "  tcp     Monte Carlo of the TCP methods against noise, cone and frames\n"
        "  codes   target naming on rendered views: rates, wrong names, time\n"
        "  apriltag  AprilTag tiles on a dataset's images: the reader at the blobs\n"
        "          against libapriltag on the whole image, time against detection\n"
        "  track   tracking (issue 12) on rendered frame sets of the cube and the\n"
        "          artefact: FrameTracker's time against detection + naming, frame\n"
        "          sets/s from a detections log (reading and tracking, one thread),\n"
        "          peak memory of `retrotrack track --detections` on 2000 frames\n"
        "          against 100 (child processes), and pose errors against truth side\n"
        "          by side with a simple joint fit and OpenCV solvePnP on the best\n"
        "          camera\n"
        "  calibrate  network calibration (issue 13): the whole calibration of the\n"
        "          simulated calibration scenario against detecting its images, and\n"
        "          the adjustment alone for 30 to 240 frames (time, iterations,\n"
        "          accuracy against the true network)\n"
        "  run     the whole chain of `retrotrack run` (issue 14) on a simulated\n"
        "          probing run: images/s against `detect` and against decoding the\n"
        "          same images with the same threads\n"
        "\nExamples:\n"
        "  retrotrack bench detect --json\n"
        "  retrotrack bench tcp --trials 50\n"
        "\nExit codes: 0 done; 1 failed (bench codes: a wrong name), with one line on "
        "stderr; 2 usage error.\n"
        "retrotrack bench <benchmark> --help: its options.\n");
    return argc < 2 ? kExitUsage : kExitOk;
  }
  const std::string which = argv[1];
  if (which == "tcp") {
    CLI::App app("Monte Carlo of the TCP methods on simulated probing",
                 "retrotrack bench tcp");
    TcpBenchOptions o;
    AddTcpBenchFlags(&app, &o);
    SetHelpFooter(app, {"retrotrack bench tcp --trials 50"});
    return RunCommand(app, argc - 1, argv + 1, [&] { return RunTcpBench(o); });
  }
  if (which == "codes") return RunBenchCodes(argc - 1, argv + 1);
  if (which == "apriltag") {
    CLI::App app(
        "AprilTag tiles on a dataset's images: AprilTileReader at the blobs against "
        "libapriltag on the whole image, time per image against detection, tags read",
        "retrotrack bench apriltag");
    AprilTagBenchOptions o;
    app.add_option("DATASET", o.dataset, "dataset folder (or its dataset.json)")
        ->required();
    app.add_option("--object", o.objects, "object file (repeatable)")->required();
    app.add_option("--images", o.max_images, "images timed (the dataset's first)")
        ->capture_default_str();
    app.add_option("--repeats", o.repeats, "timings per image, the median kept")
        ->capture_default_str();
    bool reader_only = false;
    app.add_flag("--reader-only", reader_only, "skip libapriltag on the whole image");
    app.add_flag("--json", o.json, "last line: one JSON object");
    SetHelpFooter(app, {"retrotrack bench apriltag plate_run --object plate.json "
                        "--object calib/cube.json"});
    return RunCommand(app, argc - 1, argv + 1, [&] {
      o.whole_image = !reader_only;
      return RunAprilTagBench(o);
    });
  }
  if (which == "track") return RunBenchTrack(argc - 1, argv + 1);
  if (which == "calibrate") return RunBenchCalibrate(argc - 1, argv + 1);
  if (which == "run") return RunBenchRun(argc - 1, argv + 1);
  if (which == "detect") {
    CLI::App app("Detector accuracy and speed against OpenCV",
                 "retrotrack bench detect");
    DetectBenchOptions o;
    app.add_option("--accuracy-images", o.accuracy_images,
                   "rendered images for the accuracy table")
        ->capture_default_str();
    app.add_option("--speed-images", o.speed_images, "rendered images for the timings")
        ->capture_default_str();
    app.add_option("--repeats", o.repeats, "timings per image, the median kept")
        ->capture_default_str();
    app.add_option("--seed", o.seed, "random seed of the scenes")
        ->capture_default_str();
    app.add_flag("--json", o.json, "last line: one JSON object");
    app.add_flag("--verbose", o.verbose, "list the isolated targets retrotrack missed");
    SetHelpFooter(app, {"retrotrack bench detect --json"});
    return RunCommand(app, argc - 1, argv + 1, [&] { return RunDetectBench(o); });
  }
  if (which == "render") {
    CLI::App app("Simulator rendering speed", "retrotrack bench render");
    RenderBenchOptions o;
    app.add_option("--images", o.images, "images to render")->capture_default_str();
    app.add_option("--bits", o.bits, "bits per pixel of the images (8 or 16)")
        ->capture_default_str();
    app.add_flag("--json", o.json, "last line: one JSON object");
    SetHelpFooter(app, {"retrotrack bench render --images 50 --json"});
    return RunCommand(app, argc - 1, argv + 1, [&] { return RunRenderBench(o); });
  }
  std::fprintf(stderr, "retrotrack bench: unknown benchmark '%s'%s\n", which.c_str(),
               DidYouMean(which, {"detect", "render", "tcp", "codes", "apriltag",
                                  "track", "calibrate", "run"})
                   .c_str());
  return kExitUsage;
}

}  // namespace retrotrack
