// retrotrack simulate OUT [--scenario tcp|calibration] [--seed N] ...
#include <cstdio>
#include <filesystem>

#include "apps/command.h"
#include "apps/commands.h"
#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/thread_pool.h"
#include "modules/sim/simulate.h"

namespace retrotrack {

namespace {

namespace fs = std::filesystem;

// simulate writes into OUT: an empty or new folder, or with --overwrite one
// holding an earlier dataset, whose files are removed first so that none of
// its cameras or frames stays behind. Anything else is refused, unchanged.
void PrepareOutputFolder(const std::string& out_dir, bool overwrite) {
  std::error_code error;
  if (!fs::exists(out_dir, error)) return;
  if (!fs::is_directory(out_dir, error)) {
    throw IoError(out_dir + ": exists and is not a folder");
  }
  int entries = 0;
  for (auto it = fs::directory_iterator(out_dir, error);
       !error && it != fs::directory_iterator(); it.increment(error)) {
    ++entries;
  }
  if (error) throw IoError(out_dir + ": cannot list: " + error.message());
  if (entries == 0) return;
  const fs::path dataset_file = fs::path(out_dir) / "dataset.json";
  if (!overwrite) {
    throw InputError(
        out_dir + ": not empty (" + std::to_string(entries) + " entries" +
        (fs::exists(dataset_file) ? ", a dataset" : "") +
        "): nothing written; give --overwrite to replace the dataset in it, "
        "or simulate into a new folder");
  }
  if (!fs::exists(dataset_file)) {
    throw InputError(out_dir +
                     ": not empty and holds no dataset.json: --overwrite "
                     "replaces an earlier dataset only; nothing written");
  }
  Dataset old;
  try {
    old = ReadDataset(dataset_file.string());
  } catch (const std::exception& e) {
    throw InputError(std::string(e.what()) +
                     ": --overwrite cannot tell what the earlier dataset holds; "
                     "nothing written");
  }
  if (old.images.rfind("{camera}/", 0) != 0) {
    throw InputError(dataset_file.string() + ": images \"" + old.images +
                     "\" are not in a folder per camera as simulate writes them: "
                     "--overwrite replaces a simulated dataset only; nothing written");
  }
  for (const std::string& camera : old.cameras) {
    fs::remove_all(fs::path(out_dir) / camera, error);
    if (error)
      throw IoError(out_dir + "/" + camera + ": cannot remove: " + error.message());
  }
  for (const char* name :
       {"dataset.json", "truth.json", "network_truth.json", "poses_truth.csv"}) {
    fs::remove(fs::path(out_dir) / name, error);
    if (error)
      throw IoError(out_dir + "/" + name + ": cannot remove: " + error.message());
  }
}

}  // namespace

int RunSimulate(int argc, char** argv) {
  CLI::App app("Simulate the robot cell and write a dataset with truth.json",
               "retrotrack simulate");
  std::string out_dir;
  SimulateOptions options;
  int threads = 0;
  bool quiet = false;
  bool noise_free = false;
  app.add_option("OUT", out_dir, "output dataset folder")->required();
  app.add_option("--scenario", options.scenario, "tcp or calibration")
      ->check(CLI::IsMember({"tcp", "calibration"}))
      ->capture_default_str();
  app.add_option("--seed", options.seed, "random seed")->capture_default_str();
  auto* per_direction =
      app.add_option("--frames-per-direction", options.frames_per_direction,
                     "tcp: frames per probing direction (45 in the paper)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
  auto* positions =
      app.add_option("--positions", options.positions, "tcp: cube positions")
          ->check(CLI::Range(1, 8))
          ->capture_default_str();
  auto* repeats = app.add_option("--repeats", options.repeats,
                                 "tcp: repeats of the probing sequence")
                      ->check(CLI::PositiveNumber)
                      ->capture_default_str();
  CLI::Option* cameras =
      app.add_option("--cameras", options.cameras, "number of camera nodes")
          ->check(CLI::Range(1, 64))
          ->capture_default_str();
  app.add_option("--network", options.network_file,
                 "simulate these cameras (a network file) instead of the cell made "
                 "from --seed and --cameras")
      ->excludes(cameras);
  auto* frames = app.add_option("--frames", options.frames, "calibration: frames")
                     ->check(CLI::PositiveNumber)
                     ->capture_default_str();
  app.add_option("--bits", options.bits, "8 or 16 bits per pixel")
      ->check(CLI::IsMember({8, 16}))
      ->capture_default_str();
  app.add_option("--image-format", options.image_extension, "png or tif")
      ->check(CLI::IsMember({"png", "tif"}))
      ->capture_default_str();
  app.add_option("--threads", threads, "worker threads (0: all cores)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--cube", options.cube_file,
                 "cube object file (default: built-in calib/cube.json)");
  app.add_option("--artefact", options.artefact_file,
                 "tool object file (default: built-in calib/artefact.json)");
  app.add_option("--psf", options.render.psf_sigma_px, "PSF 1-sigma in px")
      ->check(CLI::Range(0.3, 5.0))
      ->capture_default_str();
  app.add_option("--read-noise", options.render.read_noise_dn,
                 "read noise 1-sigma, 8-bit DN")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag("--noise-free", noise_free, "no noise and no distractors");
  AddQuietFlag(app, &quiet);
  bool overwrite = false;
  app.add_flag("--overwrite", overwrite,
               "OUT may hold an earlier dataset: replace it (its cameras' folders, "
               "dataset.json, truth.json, network_truth.json, poses_truth.csv)");

  SetHelpFooter(
      app,
      {"retrotrack simulate cell --frames-per-direction 2 --positions 1 --repeats 1",
       "retrotrack simulate out/probing --scenario tcp --seed 1",
       "retrotrack simulate out/cal --scenario calibration --frames 120 --cameras 6 "
       "--bits 16",
       "retrotrack simulate out/probing --seed 2 --overwrite"});

  return RunCommand(app, argc, argv, [&]() {
    // Options of the other scenario would do nothing: say so.
    const bool tcp = options.scenario == "tcp";
    for (const CLI::Option* o : {per_direction, positions, repeats, frames}) {
      const bool for_tcp = o != frames;
      if (o->count() > 0 && for_tcp != tcp) {
        throw UsageError(o->get_name() + " is an option of --scenario " +
                         (for_tcp ? "tcp" : "calibration") + ", not of " +
                         options.scenario);
      }
    }
    PrepareOutputFolder(out_dir, overwrite);
    SetGlobalThreadCount(threads);
    if (noise_free) {
      options.render.noise = false;
      options.render.distractors = false;
    }
    ProgressPrinter progress("simulate", quiet);
    const SimulateSummary s =
        Simulate(out_dir, options, [&](int done, int total, double elapsed) {
          progress.Update(done, total, elapsed);
        });
    Summary(
        "wrote %s: %d frames, %d images, %lld target images, %.1f s (%.1f images/s "
        "rendered per core)\n",
        out_dir.c_str(), s.frames, s.images, s.image_points, s.seconds,
        s.render_seconds > 0 ? s.images / s.render_seconds : 0.0);
    return kExitOk;
  });
}

}  // namespace retrotrack
