// retrotrack calibrate DATASET --object FILE... --out network.json [--world W]
// retrotrack calibrate DATASET --object FILE... --network OLD --out network.json
//                      [--check check.json]
//
// Flags in, the calibration sequence (modules/bundle) over the dataset's
// images, the network file (spec section 3) out, with each camera's
// reprojection RMS and observations as optional keys; from an earlier
// network, the new one in its world and the network check (spec section 10).
#include <chrono>
#include <cstdio>

#include "apps/command.h"
#include "apps/commands.h"
#include "modules/bundle/calibrate_sequence.h"
#include "modules/bundle/compare.h"
#include "modules/bundle/export.h"
#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/network.h"
#include "modules/core/network_check.h"
#include "modules/core/object.h"
#include "modules/core/thread_pool.h"

namespace retrotrack {

namespace {

// The check's lines, and its file when asked for.
void PrintCheck(const Network& reference, const CalibrationRun& run,
                const std::string& reference_path, const std::string& check_path) {
  // rms before: this dataset through the earlier network.
  const NetworkCheck check =
      ToNetworkCheck(reference, run.result, run.check, reference_path);
  if (!check_path.empty()) WriteNetworkCheck(check_path, check);
  std::string moved;
  for (const NetworkCheckCamera& c : check.cameras) {
    std::printf(
        "  %-8s %-6s dt %7.4f mm (limit %.4f), dr %7.5f deg (limit %.5f), rms %.4f px "
        "before, %.4f px after\n",
        c.id.c_str(), c.moved ? "MOVED" : "stayed", c.dt_mm,
        c.extra["limit_dt_mm"].get<double>(), c.dr_deg,
        c.extra["limit_dr_deg"].get<double>(), c.rms_px_before, c.rms_px_after);
    if (c.moved) moved += (moved.empty() ? "" : ", ") + c.id;
  }
  std::printf("%s%s: %s\n",
              check_path.empty() ? "" : ("wrote " + check_path + ": ").c_str(),
              ("against " + reference_path).c_str(),
              moved.empty() ? "no camera moved" : ("moved: " + moved).c_str());
}

}  // namespace

int RunCalibrate(int argc, char** argv) {
  CLI::App app(
      "Calibrate the camera network (intrinsics, distortion, poses) from images of "
      "known "
      "objects alone",
      "retrotrack calibrate");
  std::string dataset_path, out_path, world, compare_path, opencv_path, network_path,
      check_path;
  std::vector<std::string> object_files, fix;
  int threads = 0, rounds = 3;
  bool quiet = false;
  app.add_option("DATASET", dataset_path, "dataset folder (or its dataset.json)")
      ->required();
  app.add_option("--object", object_files,
                 "object files of the known objects in view (the calibration cube)")
      ->required();
  app.add_option("--out", out_path, "network file to write (spec section 3)")
      ->required();
  app.add_option("--world", world,
                 "the world frame: camera:ID, or object:NAME@FRAME (default: the best "
                 "connected camera's frame)");
  app.add_option(
      "--fix", fix,
      "hold parameters of every camera at their start: fx fy cx cy k1 k2 p1 p2 "
      "k3, focal, principal, distortion, intrinsics (k3: 0)");
  app.add_option("--max-rounds", rounds,
                 "renaming rounds through the network until the names stop changing")
      ->capture_default_str();
  app.add_option(
      "--opencv", opencv_path,
      "also write the network as an OpenCV FileStorage file (YAML; per camera "
      "camera_matrix, distortion_coefficients, image size, R and T)");
  app.add_option(
      "--compare", compare_path,
      "a known network (a simulated dataset's network_truth.json): print how "
      "points over the volume triangulate through the new one");
  app.add_option("--network", network_path,
                 "an earlier network of these cameras: naming through it, the "
                 "adjustment from it, the new network in its world");
  app.add_option("--check", check_path,
                 "with --network: write the network check (spec section 10): per "
                 "camera how far it moved and whether it did");
  app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress on stderr (warnings still go there)");

  return RunCommand(app, argc, argv, [&]() {
    if (threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
    if (rounds < 0) throw UsageError("--max-rounds must be 0 or more");
    if (!check_path.empty() && network_path.empty()) {
      throw UsageError("--check needs --network (the network to check against)");
    }
    if (!network_path.empty() && !world.empty()) {
      throw UsageError(
          "--world and --network: the new network is in the earlier one's world");
    }
    SetGlobalThreadCount(threads);
    const Dataset dataset = ReadDataset(dataset_path);
    std::vector<ObjectModel> objects;
    for (const std::string& f : object_files) objects.push_back(ReadObjectFile(f));
    CalibrateSequenceOptions options;
    options.max_renaming_rounds = rounds;
    options.world = world;
    try {
      options.calibrate.init.fixed_intrinsics = FixedIntrinsics(fix);
    } catch (const InputError& e) {
      throw UsageError(e.what());
    }
    options.calibrate.adjust.fixed_intrinsics = options.calibrate.init.fixed_intrinsics;
    if (!network_path.empty()) {
      options.reference = ReadNetworkFile(network_path);
      options.reference_source = network_path;
    }
    CalibrateSequence calibration(dataset, objects, object_files, options);
    ProgressPrinter progress("calibrate: detect and name", quiet);
    const auto start = std::chrono::steady_clock::now();
    auto elapsed_s = [&]() {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
    };
    const CalibrationRun run = calibration.Run(
        [&](int done, int total) { progress.Update(done, total, elapsed_s()); },
        [&](const std::string& message) {
          std::fprintf(stderr, "retrotrack calibrate: %s\n", message.c_str());
        });
    WriteNetworkFile(out_path, run.result.network);
    if (!opencv_path.empty()) WriteOpenCvNetwork(opencv_path, run.result.network);
    const AdjustSummary& s = run.result.summary;
    std::printf(
        "wrote %s: %zu cameras, world: %s; %d adjustment(s), rms %.4f px over %d "
        "target images (%d rejected); %.1f s\n",
        out_path.c_str(), run.result.network.cameras.size(),
        run.result.network.world.c_str(), run.rounds, s.rms_px, s.observations,
        s.rejected, elapsed_s());
    for (size_t c = 0; c < run.result.network.cameras.size(); ++c) {
      const Camera& cam = run.result.network.cameras[c].camera;
      std::printf(
          "  %-8s fx %9.2f fy %9.2f cx %8.2f cy %8.2f k1 %+.4f  rms %.4f px (%d)\n",
          cam.id.c_str(), cam.fx, cam.fy, cam.cx, cam.cy, cam.distortion[0],
          s.cameras[c].rms_px, s.cameras[c].observations);
    }
    if (options.reference) {
      PrintCheck(*options.reference, run, network_path, check_path);
    }
    if (!compare_path.empty()) {
      const Network truth = ReadNetworkFile(compare_path);
      // The simulated cell's working volume (modules/sim/cell.h).
      const NetworkComparison cmp =
          CompareNetworks(truth, run.result.network, Eigen::Vector3d(900, 0, 600),
                          Eigen::Vector3d(600, 600, 350));
      std::printf(
          "against %s: %d points over the volume triangulate to %.4f mm RMS after a "
          "rigid alignment, scale %+.1f ppm, distances %.4f mm RMS\n",
          compare_path.c_str(), cmp.points, cmp.rms_mm, cmp.scale_ppm,
          cmp.distance_rms_mm);
    }
    if (run.failed > 0) {
      std::fprintf(
          stderr,
          "retrotrack calibrate: %lld image(s) could not be used (unreadable or "
          "wrongly sized); see above\n",
          run.failed);
      return kExitFailure;
    }
    return kExitOk;
  });
}

}  // namespace retrotrack
