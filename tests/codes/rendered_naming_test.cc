// Naming on rendered images (ImageRenderer + DetectBlobs, bench/codes_bench.h):
// 100 scenes of the cube and the artefact, 4 cameras, glints; no wrong name
// with intrinsics (without: see the bound below). `retrotrack bench codes` runs the
// same on more views and prints the rates.
#include "bench/codes_bench.h"

#include <cstdio>

#include <gtest/gtest.h>

namespace retrotrack {
namespace {

TEST(RenderedNaming, NoWrongNameWithAndWithoutIntrinsics) {
  CodesBenchOptions options;
  options.scenes = 100;
  options.seed = 7;
  options.threads = 2;
  const CodesBenchResult r = EvaluateRenderedNaming(options);
  for (const NamingTally* t : {&r.with_intrinsics, &r.without_intrinsics}) {
    std::printf(
        "%s: %lld images, named %.2f%% of visible, %.2f%% of detected, %lld wrong\n",
        t == &r.with_intrinsics ? "with intrinsics" : "without intrinsics", t->images,
        100 * t->RateVisible(), 100 * t->RateDetected(), t->wrong);
    for (const std::string& w : t->wrong_examples)
      std::printf("  wrong: %s\n", w.c_str());
    EXPECT_EQ(t->images, 400);
    // No wrong name, with or without intrinsics (merged blobs split too).
    EXPECT_EQ(t->wrong, 0);
    // Measured 98.3% (with) and 96.7% (without) of visible targets here,
    // 99.0% and 97.8% of detected ones.
    EXPECT_GE(t->RateDetected(), 0.975);
    EXPECT_GE(t->RateVisible(), 0.96);
  }
}

}  // namespace
}  // namespace retrotrack
