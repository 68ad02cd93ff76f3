// `retrotrack bench render`: 5 MP images of the default cell rendered per
// second on one core (the renderer alone, no file writing).
#pragma once

namespace retrotrack {

struct RenderBenchOptions {
  int images = 24;
  int bits = 8;
  bool json = false;
};

int RunRenderBench(const RenderBenchOptions& options);

}  // namespace retrotrack
