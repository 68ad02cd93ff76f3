// retrotrack simulate OUT [--scenario tcp|calibration] [--seed N] ...
#include <cstdio>

#include "apps/command.h"
#include "apps/commands.h"
#include "modules/core/thread_pool.h"
#include "modules/sim/simulate.h"

namespace retrotrack {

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
  app.add_option("--frames-per-direction", options.frames_per_direction,
                 "tcp: frames per probing direction (45 in the paper)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--positions", options.positions, "tcp: cube positions")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  app.add_option("--repeats", options.repeats, "tcp: repeats of the probing sequence")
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
  app.add_option("--frames", options.frames, "calibration: frames")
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
  app.add_flag("--quiet", quiet, "no progress on stderr");

  return RunCommand(app, argc, argv, [&]() {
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
    std::printf(
        "wrote %s: %d frames, %d images, %lld target images, %.1f s (%.1f images/s "
        "rendered per core)\n",
        out_dir.c_str(), s.frames, s.images, s.image_points, s.seconds,
        s.render_seconds > 0 ? s.images / s.render_seconds : 0.0);
    return kExitOk;
  });
}

}  // namespace retrotrack
