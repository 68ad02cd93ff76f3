#include "bench/codes_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <random>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/core/thread_pool.h"
#include "modules/detect/detect.h"
#include "modules/naming/identify.h"
#include "modules/sim/cell.h"
#include "modules/sim/render.h"
#include "modules/sim/simulate.h"

namespace retrotrack {

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

constexpr double kImageGatePx = 1.0;

int AngleBin(double deg) { return std::clamp(static_cast<int>(deg / 10.0), 0, 8); }

void ClassifyUndetected(const TruthImagePoint& point, const std::vector<Blob>& blobs,
                        const std::vector<Blob>& rejected, NamingTally* tally) {
  const double u = point.u + point.centroid_du, v = point.v + point.centroid_dv;
  for (const Blob& blob : rejected) {
    if (InsideBlob(blob, u, v, 0.5)) {
      ++tally->undetected_rejected[static_cast<int>(blob.reject)];
      return;
    }
  }
  for (const Blob& blob : blobs) {
    if (InsideBlob(blob, u, v, 0.5)) {
      ++tally->undetected_in_blob;
      return;
    }
  }
  ++tally->undetected_no_blob;
}

// Scores the names of one image against its truth points.
void Score(const std::vector<ObjectModel>& objects,
           const std::vector<TruthImagePoint>& truth,
           const std::vector<TruthImagePoint>& faint, const std::vector<Blob>& blobs,
           const std::vector<Blob>& rejected, const std::vector<std::string>& names,
           const std::string& where, size_t max_examples, size_t max_missed,
           NamingTally* tally) {
  ++tally->images;
  // Each blob's nearest truth point within its image's reach; each truth
  // point's nearest such blob is its image.
  std::vector<int> truth_of_blob(blobs.size(), -1);
  std::vector<double> dist_of_blob(blobs.size(), 0);
  std::vector<int> blob_of_truth(truth.size(), -1);
  for (size_t b = 0; b < blobs.size(); ++b) {
    double best = 1e18;
    for (size_t t = 0; t < truth.size(); ++t) {
      const double du = blobs[b].u - (truth[t].u + truth[t].centroid_du);
      const double dv = blobs[b].v - (truth[t].v + truth[t].centroid_dv);
      const double d = std::sqrt(du * du + dv * dv);
      // A blob is a target's image when its centre is that of the
      // target's noise-free image to within kImageGatePx: merged images of
      // two dots (centres between them) are not the image of either.
      const double gate = kImageGatePx;
      if (d <= gate && d < best) {
        best = d;
        truth_of_blob[b] = static_cast<int>(t);
      }
    }
    dist_of_blob[b] = best;
    const int t = truth_of_blob[b];
    if (t >= 0 && (blob_of_truth[t] < 0 || best < dist_of_blob[blob_of_truth[t]])) {
      blob_of_truth[t] = static_cast<int>(b);
    }
  }
  std::vector<std::string> named_objects;
  for (const std::string& n : names) {
    if (n.empty()) continue;
    const std::string object = n.substr(0, n.find('/'));
    if (std::find(named_objects.begin(), named_objects.end(), object) ==
        named_objects.end()) {
      named_objects.push_back(object);
    }
  }
  // Objects with a tile whose four dots all have their own blob.
  std::vector<std::string> readable;
  for (const ObjectModel& object : objects) {
    for (const Tile& tile : object.tiles) {
      int found = 0;
      for (const std::string& target : tile.targets) {
        const std::string full = object.name + "/" + target;
        for (size_t t = 0; t < truth.size(); ++t) {
          if (truth[t].target == full && blob_of_truth[t] >= 0) ++found;
        }
      }
      if (found == 4) readable.push_back(object.name);
    }
  }
  for (size_t t = 0; t < truth.size(); ++t) {
    const int bin = AngleBin(truth[t].view_angle_deg);
    ++tally->visible;
    ++tally->by_angle_visible[bin];
    const int b = blob_of_truth[t];
    if (b < 0) {
      ClassifyUndetected(truth[t], blobs, rejected, tally);
      const std::string object = truth[t].target.substr(0, truth[t].target.find('/'));
      tally->undetected_of_named_object +=
          std::find(named_objects.begin(), named_objects.end(), object) !=
          named_objects.end();
      continue;
    }
    ++tally->detected;
    ++tally->by_angle_detected[bin];
    if (names[b] == truth[t].target) {
      ++tally->named;
      ++tally->by_angle_named[bin];
      if (dist_of_blob[b] > 0.5) ++tally->biased;
      if (blobs[b].deblended) {
        ++tally->deblended_named;
        tally->deblended_err2 += dist_of_blob[b] * dist_of_blob[b];
        tally->deblended_max = std::max(tally->deblended_max, dist_of_blob[b]);
      } else {
        tally->err2 += dist_of_blob[b] * dist_of_blob[b];
      }
      continue;
    }
    const std::string object = truth[t].target.substr(0, truth[t].target.find('/'));
    const bool object_named = std::find(named_objects.begin(), named_objects.end(),
                                        object) != named_objects.end();
    ++(object_named ? tally->missed_target : tally->missed_object_unnamed);
    if (!object_named &&
        std::find(readable.begin(), readable.end(), object) == readable.end()) {
      ++tally->missed_no_tile;
    }
    if (tally->missed_examples.size() < max_missed) {
      char line[256];
      std::snprintf(
          line, sizeof(line),
          "%s: %s at (%.1f, %.1f) view %.0f deg, blob %.1fx%.1f px (pred %.1f)%s",
          where.c_str(), truth[t].target.c_str(), truth[t].u, truth[t].v,
          truth[t].view_angle_deg, blobs[b].major_px, blobs[b].minor_px,
          truth[t].diameter_px,
          object_named ? ""
          : std::find(readable.begin(), readable.end(), object) == readable.end()
              ? ", object unnamed, no tile readable"
              : ", object unnamed");
      tally->missed_examples.push_back(line);
    }
  }
  for (size_t b = 0; b < blobs.size(); ++b) {
    if (names[b].empty()) continue;
    const int t = truth_of_blob[b];
    if (t >= 0 && blob_of_truth[t] == static_cast<int>(b) &&
        names[b] == truth[t].target)
      continue;
    if (t < 0) {
      bool faint_image = false;
      for (const TruthImagePoint& p : faint) {
        faint_image = faint_image ||
                      (p.target == names[b] &&
                       std::hypot(blobs[b].u - (p.u + p.centroid_du),
                                  blobs[b].v - (p.v + p.centroid_dv)) <= kImageGatePx);
      }
      if (faint_image) {
        ++tally->named_faint;
        continue;
      }
    }
    ++tally->wrong;
    if (tally->wrong_examples.size() < max_examples) {
      char line[256];
      std::snprintf(
          line, sizeof(line), "%s: blob (%.1f, %.1f) %.1f px named %s, truth %s",
          where.c_str(), blobs[b].u, blobs[b].v, blobs[b].diameter_px, names[b].c_str(),
          t < 0 ? "none (distractor or merged dots)" : truth[t].target.c_str());
      tally->wrong_examples.push_back(line);
    }
  }
}

void DumpImage(const std::string& where, const std::vector<TruthImagePoint>& truth,
               const std::vector<Blob>& blobs, const std::vector<std::string>& names) {
  std::printf("%s: %zu truth points, %zu blobs\n", where.c_str(), truth.size(),
              blobs.size());
  for (const TruthImagePoint& t : truth) {
    std::printf("  truth %-14s %8.2f %8.2f d %5.1f view %4.1f\n", t.target.c_str(),
                t.u + t.centroid_du, t.v + t.centroid_dv, t.diameter_px,
                t.view_angle_deg);
  }
  for (size_t b = 0; b < blobs.size(); ++b) {
    std::printf(
        "  blob %3zu %8.2f %8.2f %5.1fx%4.1f d %5.1f q %.2f peak %3.0f bg %4.1f %s\n",
        b, blobs[b].u, blobs[b].v, blobs[b].major_px, blobs[b].minor_px,
        blobs[b].diameter_px, blobs[b].quality, blobs[b].peak, blobs[b].background,
        names[b].c_str());
  }
}

void PrintTally(const char* mode, const NamingTally& t, double detect_ms_per_image) {
  const double name_ms = t.images ? t.naming_ms / t.images : 0.0;
  std::printf("\n%s: %lld images\n", mode, t.images);
  std::printf("  visible targets %lld, detected %lld (%.2f%%), named correctly %lld\n",
              t.visible, t.detected, t.visible ? 100.0 * t.detected / t.visible : 0.0,
              t.named);
  std::printf("  named / visible  %.2f%%\n", 100.0 * t.RateVisible());
  std::printf("  named / detected %.2f%%\n", 100.0 * t.RateDetected());
  std::printf("  wrong names      %lld\n", t.wrong);
  std::printf(
      "  named faint      %lld (images of their targets below the truth's "
      "visibility threshold: not wrong, not counted)\n",
      t.named_faint);
  std::printf(
      "  detected, unnamed: %lld with the object unnamed (%lld of them with no tile "
      "whose "
      "four dots were detected), %lld of named objects; %lld named blobs off centre by "
      "> "
      "0.5 px\n",
      t.missed_object_unnamed, t.missed_no_tile, t.missed_target, t.biased);
  std::printf(
      "  targets measured by stage 4's fits (merged blobs, images in none): %lld "
      "(%.2f per image), %lld of them named correctly, centre error rms %.3f px, max "
      "%.3f px (other named: rms %.3f "
      "px)\n",
      t.deblended, t.images ? double(t.deblended) / t.images : 0.0, t.deblended_named,
      t.deblended_named ? std::sqrt(t.deblended_err2 / t.deblended_named) : 0.0,
      t.deblended_max,
      t.named > t.deblended_named ? std::sqrt(t.err2 / (t.named - t.deblended_named))
                                  : 0.0);
  std::printf(
      "  visible, undetected (%lld of named objects): %lld inside another target's "
      "blob, %lld no blob",
      t.undetected_of_named_object, t.undetected_in_blob, t.undetected_no_blob);
  for (int r = 1; r < 16; ++r) {
    if (t.undetected_rejected[r] > 0) {
      std::printf(", %lld rejected %s", t.undetected_rejected[r],
                  RejectReasonName(static_cast<RejectReason>(r)));
    }
  }
  std::printf("\n");
  std::printf("  naming %.3f ms per image = %.1f%% of detection (%.3f ms)\n", name_ms,
              detect_ms_per_image > 0 ? 100.0 * name_ms / detect_ms_per_image : 0.0,
              detect_ms_per_image);
  if (t.images > 0) {
    std::printf(
        "  of which tiles %.3f ms, poses %.3f ms, splitting %.3f ms; %.1f tile "
        "readings per "
        "image\n",
        t.tiles_ms / t.images, t.pose_ms / t.images, t.split_ms / t.images,
        double(t.seeds) / t.images);
  }
  std::printf("  view angle | visible | detected | named/visible | named/detected\n");
  for (int b = 0; b < 9; ++b) {
    if (t.by_angle_visible[b] == 0) continue;
    std::printf("  %2d-%2d deg  | %7lld | %8lld | %12.2f%% | %13.2f%%\n", 10 * b,
                10 * b + 10, t.by_angle_visible[b], t.by_angle_detected[b],
                100.0 * t.by_angle_named[b] / t.by_angle_visible[b],
                t.by_angle_detected[b]
                    ? 100.0 * t.by_angle_named[b] / t.by_angle_detected[b]
                    : 0.0);
  }
  for (const std::string& w : t.wrong_examples) std::printf("  wrong: %s\n", w.c_str());
  for (const std::string& m : t.missed_examples)
    std::printf("  missed: %s\n", m.c_str());
}

nlohmann::json TallyJson(const NamingTally& t, double detect_ms_per_image) {
  nlohmann::json j;
  j["images"] = t.images;
  j["visible"] = t.visible;
  j["detected"] = t.detected;
  j["named"] = t.named;
  j["wrong"] = t.wrong;
  j["named_faint"] = t.named_faint;
  j["deblended"] = t.deblended;
  j["named_over_visible"] = t.RateVisible();
  j["named_over_detected"] = t.RateDetected();
  const double name_ms = t.images ? t.naming_ms / t.images : 0.0;
  j["naming_ms_per_image"] = name_ms;
  j["naming_over_detection"] =
      detect_ms_per_image > 0 ? name_ms / detect_ms_per_image : 0.0;
  nlohmann::json bins = nlohmann::json::array();
  for (int b = 0; b < 9; ++b) {
    bins.push_back({{"deg", {10 * b, 10 * b + 10}},
                    {"visible", t.by_angle_visible[b]},
                    {"detected", t.by_angle_detected[b]},
                    {"named", t.by_angle_named[b]}});
  }
  j["by_view_angle"] = bins;
  return j;
}

}  // namespace

void NamingTally::Merge(const NamingTally& o, size_t max_examples) {
  images += o.images;
  visible += o.visible;
  detected += o.detected;
  named += o.named;
  wrong += o.wrong;
  named_faint += o.named_faint;
  biased += o.biased;
  missed_object_unnamed += o.missed_object_unnamed;
  missed_no_tile += o.missed_no_tile;
  missed_target += o.missed_target;
  deblended += o.deblended;
  deblended_named += o.deblended_named;
  deblended_err2 += o.deblended_err2;
  deblended_max = std::max(deblended_max, o.deblended_max);
  err2 += o.err2;
  undetected_in_blob += o.undetected_in_blob;
  undetected_of_named_object += o.undetected_of_named_object;
  undetected_no_blob += o.undetected_no_blob;
  for (int r = 0; r < 16; ++r) undetected_rejected[r] += o.undetected_rejected[r];
  for (int b = 0; b < 9; ++b) {
    by_angle_visible[b] += o.by_angle_visible[b];
    by_angle_detected[b] += o.by_angle_detected[b];
    by_angle_named[b] += o.by_angle_named[b];
  }
  naming_ms += o.naming_ms;
  tiles_ms += o.tiles_ms;
  pose_ms += o.pose_ms;
  split_ms += o.split_ms;
  seeds += o.seeds;
  for (const std::string& s : o.wrong_examples) {
    if (wrong_examples.size() < max_examples) wrong_examples.push_back(s);
  }
  for (const std::string& s : o.missed_examples) {
    if (missed_examples.size() < 1000) missed_examples.push_back(s);
  }
}

void CodesBenchOptions::Check() const {
  CHECK_OPTION("CodesBenchOptions", scenes, scenes > 0);
  CHECK_OPTION("CodesBenchOptions", cameras, cameras > 0);
  CHECK_OPTION("CodesBenchOptions", streams, streams > 0);
}

CodesBenchResult EvaluateRenderedNaming(const CodesBenchOptions& options) {
  options.Check();
  const std::vector<ObjectModel> objects = {DefaultCube(), DefaultArtefact()};
  CellOptions cell;
  cell.num_cameras = options.cameras;
  cell.seed = options.seed;
  const Network network = MakeCell(cell);
  const int streams = std::clamp(options.streams, 1, options.scenes);

  CodesBenchResult result;
  std::mutex mutex;
  // Stream k names scenes k, k + streams, ... in order, with identifiers of
  // its own (without intrinsics one per camera learns its focal length).
  auto work = [&](int stream) {
    CodesBenchResult local;
    ImageRenderer renderer{RenderOptions()};
    DetectWorkspace workspace;
    IdentifyOptions identify_options;
    identify_options.focal.image_width = cell.width;
    identify_options.focal.image_height = cell.height;
    // With intrinsics the identifier keeps nothing between images; without,
    // one per camera learns that camera's focal length, as in the pipeline.
    TargetIdentifier with(objects, identify_options);
    std::vector<std::unique_ptr<TargetIdentifier>> without;
    for (size_t c = 0; c < network.cameras.size(); ++c) {
      without.push_back(std::make_unique<TargetIdentifier>(objects, identify_options));
    }
    Image image;
    std::vector<Blob> blobs, rejected, all_blobs, named_blobs;
    DetectOptions keep_rejected;
    keep_rejected.keep_rejected = true;
    std::vector<TruthImagePoint> truth;
    for (int s = stream; s < options.scenes; s += streams) {
      std::mt19937_64 rng(options.seed * 1000003ULL + static_cast<uint64_t>(s));
      const std::vector<Rigid3d> poses = RandomScenePoses(rng);
      for (size_t c = 0; c < network.cameras.size(); ++c) {
        const NetworkCamera& node = network.cameras[c];
        truth.clear();
        const Clock::time_point t0 = Clock::now();
        renderer.Render(node.camera, node.T_camera_world,
                        {{&objects[0], poses[0]}, {&objects[1], poses[1]}}, s, rng(),
                        &image, &truth);
        const Clock::time_point t1 = Clock::now();
        // Naming gets the rejected blobs too (stage 4 splits merged ones),
        // as in `retrotrack detect --object`.
        DetectBlobs(image, keep_rejected, &workspace, &all_blobs);
        const Clock::time_point t2 = Clock::now();
        local.render_ms += Ms(t0, t1);
        local.detect_ms += Ms(t1, t2);
        ++local.images;
        const std::string where = "scene " + std::to_string(s) + " " + node.camera.id;
        for (int mode = 0; mode < (options.without_intrinsics ? 2 : 1); ++mode) {
          NamingTally& tally =
              mode == 0 ? local.with_intrinsics : local.without_intrinsics;
          const Clock::time_point a = Clock::now();
          IdentifyStats stats;
          named_blobs = all_blobs;
          const std::vector<std::string> all_names =
              (mode == 0 ? with : *without[c])
                  .Identify(image, &named_blobs, mode == 0 ? &node.camera : nullptr,
                            &stats);
          tally.naming_ms += Ms(a, Clock::now());
          blobs.clear();
          rejected.clear();
          std::vector<std::string> names;
          for (size_t b = 0; b < named_blobs.size(); ++b) {
            if (named_blobs[b].reject == RejectReason::kNone) {
              blobs.push_back(named_blobs[b]);
              names.push_back(all_names[b]);
            } else {
              rejected.push_back(named_blobs[b]);
            }
          }
          tally.deblended += stats.deblended;
          tally.tiles_ms += stats.tiles_ms + stats.apriltag_ms;
          tally.pose_ms += stats.pose_ms;
          tally.split_ms += stats.split_ms;
          tally.seeds += stats.seeds;
          if (s == options.dump_scene) {
            std::lock_guard<std::mutex> lock(mutex);
            DumpImage(where + (mode == 0 ? " with" : " without"), truth, blobs, names);
            std::printf(
                "  stats: usable %d, dot4 candidates %d, seeds %d, tiles confirmed %d, "
                "dropped %d, conflicts %d, focal %.1f, named %d, sightings %zu\n",
                stats.usable_blobs, stats.dot4_candidates, stats.seeds,
                stats.tiles_confirmed, stats.tiles_dropped, stats.conflicts,
                stats.focal_px, stats.named, stats.sightings.size());
          }
          Score(objects, truth, renderer.faint(), blobs, rejected, names, where,
                options.print_wrong, options.print_missed, &tally);
        }
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    result.images += local.images;
    result.render_ms += local.render_ms;
    result.detect_ms += local.detect_ms;
    result.with_intrinsics.Merge(local.with_intrinsics, options.print_wrong);
    result.without_intrinsics.Merge(local.without_intrinsics, options.print_wrong);
  };
  GlobalThreadPool().ParallelFor(streams, [&](int stream, int) { work(stream); });
  return result;
}

int RunCodesBench(const CodesBenchOptions& options) {
  const Clock::time_point start = Clock::now();
  const CodesBenchResult r = EvaluateRenderedNaming(options);
  const double detect_ms = r.images ? r.detect_ms / r.images : 0.0;
  std::printf(
      "bench codes: %d scenes x %d cameras = %lld rendered 5 MP views (cube + artefact "
      "at "
      "random poses, glints), DetectBlobs + TargetIdentifier, %.1f s\n",
      options.scenes, options.cameras, r.images,
      std::chrono::duration<double>(Clock::now() - start).count());
  std::printf("render %.2f ms, DetectBlobs %.3f ms per image\n",
              r.images ? r.render_ms / r.images : 0.0, detect_ms);
  PrintTally("with intrinsics", r.with_intrinsics, detect_ms);
  if (options.without_intrinsics) {
    PrintTally("without intrinsics", r.without_intrinsics, detect_ms);
  }
  const long long wrong = r.with_intrinsics.wrong + r.without_intrinsics.wrong;
  if (options.json) {
    nlohmann::json j;
    j["views"] = r.images;
    j["detect_ms_per_image"] = detect_ms;
    j["with_intrinsics"] = TallyJson(r.with_intrinsics, detect_ms);
    if (options.without_intrinsics) {
      j["without_intrinsics"] = TallyJson(r.without_intrinsics, detect_ms);
    }
    j["wrong"] = wrong;
    std::printf("%s\n", j.dump().c_str());
  }
  return wrong == 0 ? 0 : 1;
}

std::vector<Rigid3d> RandomScenePoses(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(-1, 1);
  std::normal_distribution<double> gauss(0, 1);
  const Eigen::Vector3d centre(900, 0, 600), half(550, 550, 350);
  std::vector<Rigid3d> poses;
  while (poses.size() < 2) {
    const Eigen::Vector3d t =
        centre +
        Eigen::Vector3d(half.x() * uni(rng), half.y() * uni(rng), half.z() * uni(rng));
    bool clear = true;
    for (const Rigid3d& p : poses) clear = clear && (p.translation - t).norm() >= 260.0;
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(gauss(rng), gauss(rng), gauss(rng), gauss(rng)).normalized();
    if (clear) poses.emplace_back(q, t);
  }
  return poses;
}

}  // namespace retrotrack
