// `retrotrack simulate`: writes a dataset of the simulated cell (spec
// sections 4 and 5) frame by frame: dataset.json, one image per camera and
// frame, truth.json streamed, network_truth.json (the true network as a
// network file) and poses_truth.csv (the true poses as a pose log). Images
// and truth rows are written as each frame is rendered: memory holds one
// frame's images, whatever the number of frames.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "modules/core/object.h"
#include "modules/sim/cell.h"
#include "modules/sim/motion.h"
#include "modules/sim/render.h"

namespace retrotrack {

struct SimulateOptions {
  std::string scenario = "tcp";  // tcp | calibration
  uint64_t seed = 1;
  int frames_per_direction = 5;
  int positions = 2;
  int repeats = 3;
  int cameras = 4;
  int frames = 120;  // calibration
  int bits = 8;
  std::string image_extension = "png";  // png | tif
  std::string cube_file;                // empty: the built-in calib/cube.json
  std::string artefact_file;            // empty: the built-in calib/artefact.json
  // The cameras from this network file instead of the cell made from seed
  // and cameras (a cell with a knocked node, a calibrated network).
  std::string network_file;
  RenderOptions render;

  void Check() const;  // throws OptionError naming the field out of range
};

struct SimulateSummary {
  int frames = 0;
  int images = 0;
  long long image_points = 0;
  double seconds = 0;
  double render_seconds = 0;  // summed over threads, excluding file writing
};

// Progress callback: frames done, frames in all, seconds since start.
using ProgressFn = std::function<void(int, int, double)>;

// Renders a frame's images in parallel on GlobalThreadPool() (its size set
// by SetGlobalThreadCount); the files do not depend on the number of threads.
SimulateSummary Simulate(const std::string& out_dir, const SimulateOptions& options,
                         const ProgressFn& progress = nullptr);

// The objects of calib/ compiled into the binary.
ObjectModel DefaultCube();
ObjectModel DefaultArtefact();

}  // namespace retrotrack
