// retrotrack calibrate DATASET --object FILE... --out network.json [--world W]
// retrotrack calibrate DATASET --object FILE... --network OLD --out network.json
//                      [--check check.json]
//
// Flags in, the calibration sequence (modules/bundle) over the dataset's
// images, the network file (spec section 3) out, with each camera's
// reprojection RMS, observations and distortion model as optional keys, and
// the scale's source and uncertainty; from an earlier network, the new one in
// its world and the network check (spec section 10).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "apps/calibrate_command.h"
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
    Summary(
        "  %-8s %-6s dt %7.4f mm (limit %.4f), dr %7.5f deg (limit %.5f), rms %.4f px "
        "before, %.4f px after\n",
        c.id.c_str(), c.moved ? "MOVED" : "stayed", c.dt_mm,
        c.extra["limit_dt_mm"].get<double>(), c.dr_deg,
        c.extra["limit_dr_deg"].get<double>(), c.rms_px_before, c.rms_px_after);
    if (c.moved) moved += (moved.empty() ? "" : ", ") + c.id;
  }
  Summary("%s%s: %s\n",
          check_path.empty() ? "" : ("wrote " + check_path + ": ").c_str(),
          ("against " + reference_path).c_str(),
          moved.empty() ? "no camera moved" : ("moved: " + moved).c_str());
}

// --colmap DIR can be made (one level) before the images are read.
void CheckColmapFolder(const std::string& dir) {
  namespace fs = std::filesystem;
  const fs::path path(dir);
  std::error_code error;
  if (fs::exists(path, error)) {
    if (!fs::is_directory(path, error))
      throw IoError("--colmap " + dir + ": exists and is not a folder");
    return;
  }
  fs::path normal = path.lexically_normal();
  if (!normal.has_filename()) normal = normal.parent_path();  // "DIR/"
  const fs::path parent = normal.parent_path();
  if (!parent.empty() && !fs::is_directory(parent, error)) {
    throw IoError("--colmap " + dir + ": its parent folder " + parent.string() +
                  " does not exist");
  }
}

void WriteColmap(const std::string& dir, const CalibrationResult& result) {
  const ColmapExport colmap = WriteColmapModel(dir, result);
  for (const std::string& w : colmap.warnings)
    std::fprintf(stderr, "retrotrack calibrate: %s\n", w.c_str());
  Summary(
      "wrote %s: COLMAP text model, %d cameras, %d images, %d keypoints, %d "
      "points (seen by 2+ cameras) with %d observations\n",
      dir.c_str(), colmap.cameras, colmap.images, colmap.keypoints, colmap.points,
      colmap.observations);
}

void AddFlags(CLI::App& app, CalibrateFlags* f) {
  app.add_option("DATASET", f->dataset, "dataset folder (or its dataset.json)")
      ->required();
  app.add_option("--object", f->objects,
                 "object files of the known objects in view (the calibration cube)")
      ->required();
  app.add_option("--out", f->out, "network file to write (spec section 3)")->required();
  app.add_option("--world", f->world,
                 "the world frame: camera:ID, or object:NAME@FRAME (default: the best "
                 "connected camera's frame)");
  auto* network =
      app.add_option("--network", f->network,
                     "an earlier network of these cameras: naming through it, the "
                     "adjustment from it, the new network in its world");
  app.add_option("--check", f->check,
                 "with --network: write the network check (spec section 10): per "
                 "camera how far it moved and whether it did")
      ->needs(network);
  app.add_option("--fix", f->fix,
                 "hold parameters of every camera at their start: fx fy cx cy k1 k2 p1 "
                 "p2 k3 k4 k5 k6 s1 s2 s3 s4 tauX tauY, focal, principal, distortion, "
                 "intrinsics (k3: 0); or a camera's id: all its intrinsics (at the "
                 "--network's values, else at its own start)");
  app.add_option("--distortion", f->distortion,
                 "distortion coefficients per camera: auto (5, or OpenCV's 8, 12 or 14 "
                 "where the residuals show the lens needs them), or 5, 8, 12, 14 for "
                 "every camera")
      ->check(CLI::IsMember({"auto", "5", "8", "12", "14"}))
      ->capture_default_str();
  auto* refine = app.add_option(
      "--refine-objects", f->refine_dir,
      "refine the objects' target coordinates with the network and write "
      "the refined object files into this folder");
  app.add_option("--target-sigma", f->target_sigma_mm,
                 "with --refine-objects: mm per axis a target may sit off its file "
                 "when the file states no sigma_mm")
      ->capture_default_str()
      ->needs(refine);
  app.add_option("--scale-distance", f->scale_distances,
                 "A,B,MM[,SIGMA]: targets A and B (NAME or OBJECT:NAME) certified MM "
                 "apart (SIGMA mm, default 0.001); sets the scale instead of the "
                 "object file");
  app.add_option("--max-rounds", f->rounds,
                 "renaming rounds through the network until the names stop changing")
      ->capture_default_str();
  app.add_option("--opencv", f->opencv,
                 "also write the network as an OpenCV FileStorage file (YAML; per "
                 "camera camera_matrix, distortion_coefficients, image size, R and T)");
  app.add_option("--colmap", f->colmap,
                 "also write a COLMAP text model into this folder (created if "
                 "missing): the cameras (FULL_OPENCV), one image per camera at its "
                 "pose with the kept observations as keypoints, the targets two "
                 "cameras or more saw at each adjusted frame as points with their "
                 "tracks");
  app.add_option(
      "--compare", f->compare,
      "a known network (a simulated dataset's network_truth.json): print how "
      "points over the volume triangulate through the new one");
  app.add_option("--threads", f->threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_flag("--allow-missing", f->allow_missing,
               "leave out, with a warning, a camera that never sees enough of the "
               "objects (default: exit 1 naming it)");
  AddQuietFlag(app, &f->quiet);
}

// The network's scale: where it comes from and how well it is known.
nlohmann::json ScaleNote(const CalibrateFlags& f,
                         const std::vector<ObjectModel>& objects,
                         const std::vector<ScaleDistance>& distances) {
  if (!distances.empty()) {
    const ScaleDistance& d = distances.front();
    return {{"source", "certified distance " + d.text + " (--scale-distance)"},
            {"sigma_ppm", 1e6 * d.sigma_mm / d.mm}};
  }
  double sigma = 0;
  for (const ObjectModel& o : objects) sigma = std::max(sigma, FileScaleSigmaPpm(o));
  nlohmann::json note = {{"source", "object file(s) " + [&]() {
                            std::string s;
                            for (const std::string& p : f.objects)
                              s += (s.empty() ? "" : ", ") + p;
                            return s;
                          }()}};
  if (sigma > 0) {
    note["sigma_ppm"] = sigma;
  } else {
    note["sigma_ppm"] = nullptr;
    note["note"] =
        "the object files state no sigma_mm: the scale is as good as they are";
  }
  return note;
}

void WriteRefinedObjects(const std::string& dir, const RefinedObjects& refined,
                         const std::vector<ObjectModel>& objects) {
  std::error_code ec;
  std::filesystem::create_directory(dir, ec);
  if (!std::filesystem::is_directory(dir)) {
    throw IoError(dir + ": cannot create the folder for --refine-objects");
  }
  for (size_t o = 0; o < refined.objects.size(); ++o) {
    const std::string path = dir + "/" + objects[o].name + ".json";
    WriteObjectFile(path, refined.objects[o]);
    const RefinedObjects::PerObject& p = refined.per_object[o];
    Summary(
        "wrote %s: %d targets refined; beyond a similarity they moved %.4f mm RMS "
        "(largest %.4f mm) from the file, whose scale changed %+.1f ppm\n",
        path.c_str(), p.targets, p.moved_rms_mm, p.moved_max_mm, p.scale_ppm);
  }
}

void PrintSummary(const CalibrateFlags& f, const CalibrationRun& run, double seconds) {
  const AdjustSummary& s = run.result.summary;
  Summary(
      "wrote %s: %zu cameras, world: %s; %d adjustment(s), rms %.4f px over %d "
      "target images (%d rejected); %.1f s\n",
      f.out.c_str(), run.result.network.cameras.size(),
      run.result.network.world.c_str(), run.rounds, s.rms_px, s.observations,
      s.rejected, seconds);
  for (size_t c = 0; c < run.result.network.cameras.size(); ++c) {
    const Camera& cam = run.result.network.cameras[c].camera;
    Summary(
        "  %-8s fx %9.2f fy %9.2f cx %8.2f cy %8.2f k1 %+.4f (%2d coefficients)  "
        "rms %.4f px (%d), image covered %.0f%%\n",
        cam.id.c_str(), cam.fx, cam.fy, cam.cx, cam.cy, cam.distortion[0],
        cam.num_distortion, s.cameras[c].rms_px, s.cameras[c].observations,
        c < run.result.quality.cameras.size()
            ? 100 * run.result.quality.cameras[c].coverage.fraction
            : 0.0);
  }
  for (const ObjectQuality& o : run.result.quality.objects) {
    Summary(
        "  object %s: %d frames, turned up to %.1f deg; %d targets triangulated in "
        "frames lie %.4f mm RMS (largest %.4f mm) from their coordinates\n",
        o.name.c_str(), o.frames, o.tilt_deg, o.points, o.rms_mm, o.max_mm);
  }
  if (!f.compare.empty()) {
    const Network truth = ReadNetworkFile(f.compare);
    // The simulated cell's working volume (modules/sim/cell.h).
    const NetworkComparison cmp =
        CompareNetworks(truth, run.result.network, Eigen::Vector3d(900, 0, 600),
                        Eigen::Vector3d(600, 600, 350));
    Summary(
        "against %s: %d points over the volume triangulate to %.4f mm RMS after a "
        "rigid alignment, scale %+.1f ppm, distances %.4f mm RMS\n",
        f.compare.c_str(), cmp.points, cmp.rms_mm, cmp.scale_ppm, cmp.distance_rms_mm);
  }
}

}  // namespace

int Calibrate(const CalibrateFlags& f) {
  if (f.threads < 0) throw UsageError("--threads must be 0 (all cores) or more");
  if (f.rounds < 0) throw UsageError("--max-rounds must be 0 or more");
  if (!(f.target_sigma_mm > 0)) throw UsageError("--target-sigma must be positive");
  if (!f.network.empty() && (!f.refine_dir.empty() || f.distortion != "auto")) {
    throw UsageError(
        "--network recalibrates with the earlier network's lens models and object "
        "files: --refine-objects and --distortion go with a calibration from scratch");
  }
  if (!f.network.empty() && !f.world.empty()) {
    throw UsageError(
        "--world and --network: the new network is in the earlier one's world");
  }
  // The form of --world is the command line's; whether its camera or object
  // is in the data is the library's to say (exit 1).
  if (!f.world.empty() && f.world.rfind("camera:", 0) != 0 &&
      f.world.rfind("object:", 0) != 0) {
    throw UsageError("--world " + f.world +
                     ": expected camera:ID or object:NAME@FRAME");
  }
  SetGlobalThreadCount(f.threads);
  const Dataset dataset = ReadDataset(f.dataset);
  std::vector<ObjectModel> objects;
  for (const std::string& file : f.objects) objects.push_back(ReadObjectFile(file));
  std::vector<ScaleDistance> distances;
  for (const std::string& text : f.scale_distances) {
    distances.push_back(ScaleDistance::Parse(text, objects));
  }
  if (distances.size() > 1 && f.refine_dir.empty()) {
    throw UsageError("more than one --scale-distance needs --refine-objects");
  }
  CalibrateSequenceOptions options;
  if (f.refine_dir.empty() && !distances.empty()) {
    const double ppm = ApplyScaleDistance(distances.front(), &objects);
    Summary("--scale-distance %s: %s scaled by %+.1f ppm\n",
            distances.front().text.c_str(),
            objects[distances.front().object].name.c_str(), ppm);
  }
  options.calibrate.refine.enabled = !f.refine_dir.empty();
  options.calibrate.refine.default_sigma_mm = f.target_sigma_mm;
  if (options.calibrate.refine.enabled) options.calibrate.refine.distances = distances;
  options.max_renaming_rounds = f.rounds;
  options.calibrate.distortion.fixed_count =
      f.distortion == "auto" ? 0 : std::stoi(f.distortion);
  options.world = f.world;
  options.allow_missing = f.allow_missing;
  if (!f.network.empty()) {
    options.reference = ReadNetworkFile(f.network);
    options.reference_source = f.network;
  }
  std::vector<std::string> parameters;
  for (const std::string& name : f.fix) {
    if (IsParameterName(name)) {
      parameters.push_back(name);
    } else if (std::find(dataset.cameras.begin(), dataset.cameras.end(), name) !=
               dataset.cameras.end()) {
      options.calibrate.fixed_camera_ids.push_back(name);
    } else {
      throw UsageError("--fix " + name +
                       ": neither a parameter (fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6 s1 "
                       "s2 s3 s4 tauX tauY focal principal distortion intrinsics) nor "
                       "a camera of the dataset");
    }
  }
  options.calibrate.init.fixed_intrinsics = FixedIntrinsics(parameters);
  options.calibrate.adjust.fixed_intrinsics = options.calibrate.init.fixed_intrinsics;
  if (!f.colmap.empty()) CheckColmapFolder(f.colmap);
  // The outputs' folders before the work, so that a path that cannot be
  // written fails now rather than after the adjustment.
  for (const std::string* out : {&f.out, &f.opencv, &f.check}) {
    if (!out->empty()) CreateParent(*out);
  }
  CalibrateSequence calibration(dataset, objects, f.objects, options);
  ProgressPrinter progress("calibrate: detect and name", f.quiet);
  const auto start = std::chrono::steady_clock::now();
  auto elapsed_s = [&]() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
        .count();
  };
  CalibrationRun run = calibration.Run(
      [&](int done, int total) { progress.Update(done, total, elapsed_s()); },
      [&](const std::string& message) {
        std::fprintf(stderr, "retrotrack calibrate: %s\n", OneLine(message).c_str());
      });
  run.result.network.extra["scale"] = ScaleNote(f, objects, distances);
  if (!run.left_out.empty()) run.result.network.extra["left_out"] = run.left_out;
  for (const std::string& w : run.result.quality.warnings) {
    std::fprintf(stderr, "retrotrack calibrate: warning: %s\n", w.c_str());
  }
  WriteNetworkFile(f.out, run.result.network);
  if (!f.opencv.empty()) WriteOpenCvNetwork(f.opencv, run.result.network);
  PrintSummary(f, run, elapsed_s());
  if (!f.colmap.empty()) WriteColmap(f.colmap, run.result);
  if (options.reference) PrintCheck(*options.reference, run, f.network, f.check);
  if (!f.refine_dir.empty())
    WriteRefinedObjects(f.refine_dir, run.result.refined, objects);
  if (run.failed > 0) {
    std::fprintf(stderr,
                 "retrotrack calibrate: %lld image(s) could not be used (unreadable or "
                 "wrongly sized); see above\n",
                 run.failed);
    return kExitFailure;
  }
  return kExitOk;
}

int RunCalibrate(int argc, char** argv) {
  CLI::App app(
      "Calibrate the camera network (intrinsics, distortion, poses) from images of "
      "known objects alone",
      "retrotrack calibrate");
  CalibrateFlags flags;
  AddFlags(app, &flags);
  SetHelpFooter(
      app,
      {"retrotrack calibrate out/cal --object calib/cube.json --out out/network.json",
       "retrotrack calibrate out/cal2 --object calib/cube.json --network "
       "out/network.json \\\n      --check out/check.json --out out/network2.json",
       "retrotrack calibrate out/cal --object calib/cube.json --distortion 8 \\\n      "
       "--opencv out/network.yaml --colmap out/colmap --out out/network.json"});
  return RunCommand(app, argc, argv, [&]() { return Calibrate(flags); });
}

}  // namespace retrotrack
