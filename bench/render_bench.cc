#include "bench/render_bench.h"

#include <chrono>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "modules/sim/cell.h"
#include "modules/sim/motion.h"
#include "modules/sim/render.h"
#include "modules/sim/simulate.h"

namespace retrotrack {

int RunRenderBench(const RenderBenchOptions& options) {
  const Network network = MakeCell(CellOptions());
  const ObjectModel cube = DefaultCube(), tool = DefaultArtefact();
  TcpMotionOptions motion;
  motion.frames_per_direction = 1;
  motion.repeats = 1;
  const auto frames = MakeTcpMotion(cube, tool, motion);
  RenderOptions ro;
  ro.bits = options.bits;
  ImageRenderer renderer(ro);
  Image image;
  std::vector<TruthImagePoint> points;
  // Warm-up: tables and buffers.
  renderer.Render(network.cameras[0].camera, network.cameras[0].T_camera_world, {}, 0,
                  1, &image, &points);
  const auto t0 = std::chrono::steady_clock::now();
  long long targets = 0;
  for (int i = 0; i < options.images; ++i) {
    const SimFrame& f = frames[i % frames.size()];
    const NetworkCamera& c = network.cameras[i % network.cameras.size()];
    points.clear();
    renderer.Render(c.camera, c.T_camera_world,
                    {{&cube, f.T_world_object.at("cube")},
                     {&tool, f.T_world_object.at("artefact")}},
                    f.info.frame, i, &image, &points);
    targets += static_cast<long long>(points.size());
  }
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rate = options.images / s;
  std::printf(
      "render: %d images of %dx%d, %d-bit, %.1f targets each: %.1f ms per image, %.1f "
      "images/s on one core\n",
      options.images, network.cameras[0].camera.width, network.cameras[0].camera.height,
      options.bits, static_cast<double>(targets) / options.images,
      1000 * s / options.images, rate);
  if (options.json) {
    nlohmann::json j;
    j["images_per_s_per_core"] = rate;
    j["ms_per_image"] = 1000 * s / options.images;
    std::printf("%s\n", j.dump().c_str());
  }
  return 0;
}

}  // namespace retrotrack
