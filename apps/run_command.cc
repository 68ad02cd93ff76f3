// retrotrack run DATASET (--network FILE | --calibration CALDATASET)
//                --object FILE... --out DIR [--tool NAME] [--reference NAME]
//                [--expected X,Y,Z] [--group-by TAGS] ...
//
// Flags in; the network given, or calibrated first from --calibration (as
// `calibrate`: DIR/network.json); then the chain of modules/run in one pass
// over the images: DIR/poses.csv (with the tool's rows in the reference's
// frame), DIR/tcp.json, and the report a person reads (DIR/report.html).
// The tool and the reference are found from the objects when not given:
// the reference is the object with a `sphere` feature, the tool the other
// one (or the one with a `tcp` feature).
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <set>

#include "apps/calibrate_command.h"
#include "apps/command.h"
#include "apps/commands.h"
#include "apps/tcp_command.h"
#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/json_io.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/pose_log.h"
#include "modules/core/provenance.h"
#include "modules/core/thread_pool.h"
#include "modules/run/run_chain.h"
#include "modules/tcp/tcp_calibration.h"

namespace retrotrack {

namespace {

struct RunFlags {
  std::string dataset, network, calibration, out_dir;
  std::vector<std::string> objects;
  std::string calibration_object;  // default: the reference's file
  TcpSolveFlags solve;
  int threads = 0;
  bool quiet = false;
};

std::string Join(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& n : names) text += (text.empty() ? "" : ", ") + n;
  return text;
}

// The reference (the object with a sphere) and the tool (the other object,
// or the one with a tcp feature) where the flags leave them open.
void FindToolAndReference(const std::vector<ObjectModel>& objects, TcpSolveFlags* f) {
  if (f->reference.empty()) {
    std::vector<std::string> with_sphere;
    for (const ObjectModel& o : objects) {
      if (o.FindFeature("sphere") != nullptr && o.name != f->tool)
        with_sphere.push_back(o.name);
    }
    if (with_sphere.size() > 1) {
      throw UsageError("several objects carry a sphere (" + Join(with_sphere) +
                       "): give --reference");
    }
    if (with_sphere.size() == 1) f->reference = with_sphere.front();
  }
  if (f->tool.empty()) {
    std::vector<std::string> others, with_tcp;
    for (const ObjectModel& o : objects) {
      if (o.name == f->reference) continue;
      others.push_back(o.name);
      if (o.FindFeature("tcp") != nullptr) with_tcp.push_back(o.name);
    }
    if (others.size() == 1) {
      f->tool = others.front();
    } else if (with_tcp.size() == 1) {
      f->tool = with_tcp.front();
    } else {
      throw UsageError("cannot tell the tool among the objects (" + Join(others) +
                       "): give --tool");
    }
  }
  if (f->tool == f->reference) {
    throw UsageError("--tool and --reference are the same object (" + f->tool + ")");
  }
}

// position,repeat (those of them the frames carry): the paper's Table 1.
std::string DefaultGroupBy(const Dataset& dataset) {
  std::set<std::string> keys;
  for (const FrameInfo& frame : dataset.frames) {
    for (const auto& [key, value] : frame.tags) keys.insert(key);
  }
  std::string group_by;
  for (const char* key : {"position", "repeat"}) {
    if (keys.count(key)) group_by += (group_by.empty() ? "" : ",") + std::string(key);
  }
  return group_by;
}

int Run(RunFlags f, const std::vector<std::string>& command) {
  if (f.threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
  if (f.network.empty() == f.calibration.empty()) {
    throw UsageError("give exactly one of --network FILE and --calibration DATASET");
  }
  const auto start = std::chrono::steady_clock::now();
  const std::string start_time = UtcNow();
  auto elapsed_s = [&]() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
        .count();
  };
  SetGlobalThreadCount(f.threads);
  std::vector<ObjectModel> objects;
  for (const std::string& file : f.objects) objects.push_back(ReadObjectFile(file));
  FindToolAndReference(objects, &f.solve);
  const Dataset dataset = ReadDataset(f.dataset);
  if (f.solve.group_by.empty()) f.solve.group_by = DefaultGroupBy(dataset);
  TcpPoseLogInput input;
  TcpOptions tcp_options;
  const std::filesystem::path dir(f.out_dir);
  const std::string poses_path = (dir / "poses.csv").string();
  PrepareTcp(f.solve, objects, f.objects, poses_path, &input, &tcp_options);
  CreateFolder(f.out_dir);
  int exit_code = kExitOk;

  // 1. The network: given, or calibrated first.
  std::string network_path = f.network;
  if (!f.calibration.empty()) {
    CalibrateFlags calibrate;
    calibrate.dataset = f.calibration;
    calibrate.out = (dir / "network.json").string();
    calibrate.threads = f.threads;
    calibrate.quiet = f.quiet;
    calibrate.objects = {f.calibration_object};
    if (f.calibration_object.empty()) {
      if (f.solve.reference.empty()) {
        throw UsageError(
            "--calibration: give --calibration-object (no reference "
            "object among the objects)");
      }
      for (size_t i = 0; i < objects.size(); ++i) {
        if (objects[i].name == f.solve.reference) calibrate.objects = {f.objects[i]};
      }
    }
    if (Calibrate(calibrate) != kExitOk) exit_code = kExitFailure;
    network_path = calibrate.out;
  }
  const double calibration_s = elapsed_s();
  const Network network = ReadNetworkFile(network_path);
  std::optional<nlohmann::json> calibrated_network;
  if (!f.calibration.empty()) calibrated_network = ReadJsonFile(network_path);
  for (const std::string& id : dataset.cameras) {
    if (network.FindCamera(id) < 0) {
      throw InputError(network_path + ": camera '" + id +
                       "' of the dataset is missing");
    }
  }

  // 2. Every frame tracked, the pose log written as it goes, and the TCP.
  RunChainOptions chain;
  chain.tcp_input = input;
  chain.tcp = tcp_options;
  chain.poses_path = poses_path;
  chain.tcp_path = (dir / "tcp.json").string();
  chain.report_path = (dir / "report.html").string();
  chain.facts.dataset = f.dataset;
  chain.facts.network = network_path;
  chain.facts.objects = f.objects;
  chain.facts.command = command;
  chain.facts.start_time = start_time;
  chain.facts.expected_tcp_mm = tcp_options.expected_tcp;
  if (!f.calibration.empty()) {
    chain.facts.outputs.push_back(network_path);
    chain.facts.warnings.push_back("the network was calibrated by this run from " +
                                   f.calibration);
  }
  chain.seconds_before = calibration_s;
  chain.calibrated_network = calibrated_network ? &*calibrated_network : nullptr;
  ProgressPrinter progress("run", f.quiet);
  const auto warn = [&](const std::string& message) {
    std::fprintf(stderr, "retrotrack run: %s\n", OneLine(message).c_str());
  };
  const RunChainResult result = RunChain(
      dataset, objects, f.objects, network, chain,
      [&](int done, int total) { progress.Update(done, total, elapsed_s()); }, warn);
  const TrackTally& tally = result.tally;
  if (tally.failed > 0 || result.tcp_error.size() > 0) exit_code = kExitFailure;

  // 4. The summary.
  WarnMissingImages("retrotrack run", tally.missing, tally.missing_images);
  Summary("wrote %s: %d frames, %lld images (%lld missing, %lld unusable), %.1f s\n",
          poses_path.c_str(), tally.frames, tally.images, tally.missing, tally.failed,
          elapsed_s());
  if (result.tcp) {
    if (!f.quiet) std::cout << FormatTcpSummary(*result.tcp);
    if (ReportTcpOutcome(*result.tcp, "run") != kExitOk) exit_code = kExitFailure;
    Summary("wrote %s\n", chain.tcp_path.c_str());
  } else {
    std::fprintf(stderr, "retrotrack run: no TCP: %s\n",
                 OneLine(result.tcp_error).c_str());
  }
  Summary("wrote %s\n", chain.report_path.c_str());
  if (tally.failed > 0) {
    std::fprintf(
        stderr,
        "retrotrack run: %lld image(s) could not be used (unreadable or wrongly "
        "sized); see above\n",
        tally.failed);
  }
  return exit_code;
}

}  // namespace

int RunRun(int argc, char** argv) {
  CLI::App app(
      "The whole chain in one command: track every object in every frame, solve the "
      "TCP, write the pose log, the TCP report and an HTML report",
      "retrotrack run");
  RunFlags f;
  app.add_option("DATASET", f.dataset, "the probing dataset (folder or dataset.json)")
      ->required();
  app.add_option("--network", f.network, "camera network (spec section 3)");
  auto* calibration = app.add_option(
      "--calibration", f.calibration,
      "calibrate the network first from this dataset (writes DIR/network.json)");
  app.add_option(
         "--calibration-object", f.calibration_object,
         "with --calibration: the known object of the calibration run (default: "
         "the reference's object file)")
      ->needs(calibration);
  app.add_option("--object", f.objects, "object files of the objects to track")
      ->required();
  app.add_option("--out", f.out_dir,
                 "folder to write poses.csv, tcp.json and report.html into")
      ->required();
  AddTcpSolveFlags(app, &f.solve, /*tool_required=*/false);
  app.add_option("--threads", f.threads, "worker threads (0: all cores)")
      ->capture_default_str();
  AddQuietFlag(app, &f.quiet);
  std::vector<std::string> command = {"retrotrack"};
  for (int i = 0; i < argc; ++i) command.push_back(argv[i]);
  SetHelpFooter(
      app, {"retrotrack run out/probing --calibration out/cal --object calib/cube.json "
            "\\\n      --object calib/artefact.json --out out/run",
            "retrotrack run out/probing --network out/network.json --object "
            "calib/cube.json \\\n      --object calib/artefact.json --out out/run"});
  return RunCommand(app, argc, argv, [&]() { return Run(f, command); });
}

}  // namespace retrotrack
