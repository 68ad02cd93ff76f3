#include "bench/apriltag_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "modules/codes/apriltag_tile.h"
#include "modules/codes/codebook.h"
#include "modules/core/check.h"
#include "modules/core/dataset.h"
#include "modules/core/errors.h"
#include "modules/core/object.h"
#include "modules/detect/detect.h"
#include "modules/image/image.h"
#include "modules/naming/identify.h"

namespace retrotrack {

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The median of `repeats` timings of f (ms).
template <typename F>
double MedianMs(int repeats, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const Clock::time_point a = Clock::now();
    f();
    t.push_back(Ms(a, Clock::now()));
  }
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

double Ratio(double a, double b) { return b > 0 ? a / b : 0.0; }

}  // namespace

void AprilTagBenchOptions::Check() const {
  CHECK_OPTION("AprilTagBenchOptions", max_images, max_images >= 1);
  CHECK_OPTION("AprilTagBenchOptions", repeats, repeats >= 1);
}

int RunAprilTagBench(const AprilTagBenchOptions& options) {
  options.Check();
  const Dataset dataset = ReadDataset(options.dataset);
  std::vector<ObjectModel> objects;
  for (const std::string& f : options.objects) objects.push_back(ReadObjectFile(f));
  const CodeBook book = BuildCodeBook(objects, options.objects);
  if (!book.has_apriltag36h11 && !book.has_apriltag41h12) {
    throw InputError("bench apriltag: no object has an AprilTag tile");
  }
  // The tiles' side over dot diameter, as TargetIdentifier passes them.
  const auto [lo, hi] = AprilTileSideOverDot(book, objects);
  AprilTileReader reader(book.has_apriltag36h11, book.has_apriltag41h12,
                         AprilTileReadOptions());
  AprilTagOptions d2, d1;
  d2.quad_decimate = 2.0f;
  d1.quad_decimate = 1.0f;
  AprilTagDecoder whole2(book.has_apriltag36h11, book.has_apriltag41h12, d2);
  AprilTagDecoder whole1(book.has_apriltag36h11, book.has_apriltag41h12, d1);
  // The identifier's whole AprilTag stage (the reader, then libapriltag in
  // crops about film blobs no reading covers), as detect --object runs it.
  TargetIdentifier identifier(objects, IdentifyOptions(), options.objects);
  DetectOptions detect;
  detect.keep_rejected = true;
  DetectWorkspace workspace;
  Image image;
  std::vector<Blob> blobs;
  std::vector<char> usable;
  int images = 0;
  long long pixels = 0;
  double detect_ms = 0, read_ms = 0, whole2_ms = 0, whole1_ms = 0, stage_ms = 0;
  long long read_tags = 0, whole2_tags = 0, whole1_tags = 0, candidates = 0;
  long long stage_tags = 0, crops = 0;
  const auto known = [&](const std::vector<AprilTagReading>& rs) {
    long long n = 0;
    for (const AprilTagReading& r : rs) n += book.Find(r.family, r.id) >= 0;
    return n;
  };
  for (const FrameInfo& f : dataset.frames) {
    for (const std::string& camera : dataset.cameras) {
      if (images >= options.max_images) break;
      const std::string path = dataset.ImagePath(camera, f.frame);
      try {
        ReadImage(path, &image);
      } catch (const IoError& e) {
        std::fprintf(stderr, "bench apriltag: %s: skipped\n", e.what());
        continue;
      }
      ++images;
      pixels += static_cast<long long>(image.width) * image.height;
      detect_ms += MedianMs(options.repeats,
                            [&] { DetectBlobs(image, detect, &workspace, &blobs); });
      usable.assign(blobs.size(), 0);
      for (size_t b = 0; b < blobs.size(); ++b)
        usable[b] = blobs[b].reject == RejectReason::kNone;
      std::vector<AprilTagReading> readings;
      read_ms += MedianMs(options.repeats, [&] {
        readings = reader.Read(image, blobs, usable, lo, hi);
      });
      read_tags += known(readings);
      candidates += reader.candidates();
      std::vector<double> stage;
      for (int r = 0; r < options.repeats; ++r) {
        IdentifyStats stats;
        identifier.Identify(image, blobs, nullptr, &stats);
        stage.push_back(stats.apriltag_ms);
        if (r == 0) {
          stage_tags += stats.apriltag_readings;
          crops += stats.apriltag_crops;
        }
      }
      std::nth_element(stage.begin(), stage.begin() + stage.size() / 2, stage.end());
      stage_ms += stage[stage.size() / 2];
      if (options.whole_image) {
        std::vector<AprilTagReading> w;
        whole2_ms += MedianMs(1, [&] { w = whole2.Decode(image); });
        whole2_tags += known(w);
        whole1_ms += MedianMs(1, [&] { w = whole1.Decode(image); });
        whole1_tags += known(w);
      }
      std::fprintf(stderr, "\rbench apriltag: %d/%d images", images,
                   options.max_images);
    }
  }
  std::fprintf(stderr, "\n");
  if (images == 0) throw InputError("bench apriltag: no image read");
  const double n = images;
  std::printf(
      "AprilTag tiles on %d images of %s (%.1f MP each), one thread, medians of %d\n",
      images, options.dataset.c_str(), pixels / n / 1e6, options.repeats);
  std::printf("  %-40s %10s %12s %12s\n", "", "ms/image", "/ detection", "tags/image");
  std::printf("  %-40s %10.3f %12.3f %12s\n", "detection (DetectBlobs, rejected kept)",
              detect_ms / n, 1.0, "");
  std::printf("  %-40s %10.3f %12.3f %12.2f\n", "AprilTileReader at the blobs",
              read_ms / n, Ratio(read_ms, detect_ms), read_tags / n);
  std::printf("  %-40s %10.3f %12.3f %12.2f\n",
              "naming's AprilTag stage (reader, crops)", stage_ms / n,
              Ratio(stage_ms, detect_ms), stage_tags / n);
  if (options.whole_image) {
    std::printf("  %-40s %10.3f %12.3f %12.2f\n",
                "libapriltag, whole image, decimate 2", whole2_ms / n,
                Ratio(whole2_ms, detect_ms), whole2_tags / n);
    std::printf("  %-40s %10.3f %12.3f %12.2f\n",
                "libapriltag, whole image, decimate 1", whole1_ms / n,
                Ratio(whole1_ms, detect_ms), whole1_tags / n);
  }
  std::printf(
      "  four-dot candidates sampled: %.1f per image; film crops searched by "
      "libapriltag: %.2f per image\n",
      candidates / n, crops / n);
  if (options.json) {
    nlohmann::json j = {{"images", images},
                        {"detect_ms", detect_ms / n},
                        {"reader_ms", read_ms / n},
                        {"reader_over_detect", Ratio(read_ms, detect_ms)},
                        {"reader_tags_per_image", read_tags / n},
                        {"candidates_per_image", candidates / n},
                        {"stage_ms", stage_ms / n},
                        {"stage_over_detect", Ratio(stage_ms, detect_ms)},
                        {"stage_tags_per_image", stage_tags / n},
                        {"crops_per_image", crops / n}};
    if (options.whole_image) {
      j["libapriltag_d2_ms"] = whole2_ms / n;
      j["libapriltag_d2_tags_per_image"] = whole2_tags / n;
      j["libapriltag_d1_ms"] = whole1_ms / n;
      j["libapriltag_d1_tags_per_image"] = whole1_tags / n;
    }
    std::printf("%s\n", j.dump().c_str());
  }
  return 0;
}

}  // namespace retrotrack
