#include "modules/naming/focal_search.h"

#include <algorithm>
#include <cmath>

namespace retrotrack {
namespace naming {

namespace {

// A golden-section minimum within this fraction of the bracket's width from
// an end is taken as lying beyond it.
constexpr double kInteriorFraction = 0.02;
constexpr int kMaxBracketMoves = 4;

CameraSetup WithoutIntrinsics(const NamingModel& model, const Camera& camera,
                              bool established) {
  CameraSetup setup;
  setup.camera = camera;
  setup.intrinsics = established;
  setup.lens_known = false;
  setup.gate_px = model.options.match.gate_no_intrinsics_px;
  setup.max_rms_px = model.options.accept.max_rms_no_intrinsics_px;
  return setup;
}

// The focal length of the grid whose seed poses let the most targets agree
// (per object, the best seed pose); 0 when none does.
double GridSearch(const NamingModel& model, const ImageBlobs& blobs,
                  const std::vector<Seed>& seeds, Camera camera, double step) {
  const FocalSearchOptions& o = model.options.focal;
  const double gate = model.options.match.gate_no_intrinsics_px;
  double best_f = 0;
  int best_score = 0;
  for (double f = o.min_focal_widths * camera.width;
       f <= o.max_focal_widths * camera.width; f *= step) {
    camera.fx = camera.fy = f;
    const ObjectNamer namer(model, WithoutIntrinsics(model, camera, false), blobs);
    std::vector<int> per_object(model.objects.size(), 0);
    for (const Seed& seed : seeds) {
      const int obj = model.book.tiles[seed.tile].object;
      for (const Rigid3d& T : namer.SeedPoses(seed)) {
        per_object[obj] =
            std::max(per_object[obj],
                     namer.CountAgreeing(model.objects[obj], T,
                                         model.options.match.seed_gate_factor * gate));
      }
    }
    int score = 0;
    for (int c : per_object) score += c;
    if (score > best_score) {
      best_score = score;
      best_f = f;
    }
  }
  return best_f;
}

// Golden-section search of log f in [best_f / step, best_f * step] on the
// reprojection error of the matches in results, each object's pose
// re-solved at every f. *interior: the minimum lies inside the bracket, not
// at an end (where the error still falls beyond it: a small object far away
// trades focal length for distance, and its image barely tells them apart).
double GoldenSectionFocal(const NamingModel& model, const ImageBlobs& blobs,
                          const std::vector<PoseResult>& results, const Camera& camera,
                          double best_f, double step, bool* interior) {
  // Only the matched blobs' normalized centres change with f.
  std::vector<Eigen::Vector2d> xn(blobs.uv.size());
  auto cost = [&](double f) {
    Camera c = camera;
    c.fx = c.fy = f;
    double sum = 0;
    for (size_t o = 0; o < results.size(); ++o) {
      if (results[o].count == 0) continue;
      for (int b : results[o].blob_of_target) {
        if (b >= 0) xn[b] = c.ImageToNormalized(blobs.uv[b]);
      }
      Rigid3d T = results[o].T_camera_object;
      T.translation *= f / camera.fx;  // keeps the image scale
      if (!RefineMatches(model.objects[o], results[o].blob_of_target, xn, &T))
        return 1e18;
      int k = 0;
      const double rms = MatchResiduals(model.objects[o], c, T,
                                        results[o].blob_of_target, blobs.uv, &k);
      sum += rms * rms * k;
    }
    return sum;
  };
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  const double lo = std::log(best_f / step), hi = std::log(best_f * step);
  double a = lo, b = hi;
  double c1 = b - phi * (b - a), c2 = a + phi * (b - a);
  double f1 = cost(std::exp(c1)), f2 = cost(std::exp(c2));
  for (int it = 0; it < 24; ++it) {
    if (f1 < f2) {
      b = c2;
      c2 = c1;
      f2 = f1;
      c1 = b - phi * (b - a);
      f1 = cost(std::exp(c1));
    } else {
      a = c1;
      c1 = c2;
      f1 = f2;
      c2 = a + phi * (b - a);
      f2 = cost(std::exp(c2));
    }
  }
  const double x = 0.5 * (a + b);
  *interior =
      x - lo > kInteriorFraction * (hi - lo) && hi - x > kInteriorFraction * (hi - lo);
  return std::exp(x);
}

}  // namespace

double FocalHistory::Median() const {
  std::vector<double> sorted = focal_px_;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  return sorted[sorted.size() / 2];
}

void FocalHistory::Add(double focal_px) {
  if (static_cast<int>(focal_px_.size()) >= kSize) focal_px_.erase(focal_px_.begin());
  focal_px_.push_back(focal_px);
}

std::vector<PoseResult> NameWithoutIntrinsics(
    const NamingModel& model, const ImageBlobs& blobs, const std::vector<Seed>& seeds,
    Camera* camera, FocalHistory* history,
    std::vector<std::vector<PoseResult>>* unconfirmed) {
  const FocalSearchOptions& o = model.options.focal;
  const bool established = history->Established(o);
  const double step = established ? 1.0 + o.focal_tolerance : 1.2;
  const double best_f =
      established ? history->Median() : GridSearch(model, blobs, seeds, *camera, step);
  std::vector<PoseResult> results;
  if (!(best_f > 0)) return results;
  camera->fx = camera->fy = best_f;
  results = NameAllObjects(
      ObjectNamer(model, WithoutIntrinsics(model, *camera, established), blobs),
      model.objects.size(), seeds);
  bool any = false, interior = false;
  for (const PoseResult& r : results) any = any || r.count > 0;
  if (any) {
    // A minimum at the bracket's end lies beyond it: the bracket moves
    // there, a few times at most.
    double centre = best_f;
    for (int round = 0; round < kMaxBracketMoves && !interior; ++round) {
      centre =
          GoldenSectionFocal(model, blobs, results, *camera, centre, step, &interior);
    }
    camera->fx = camera->fy = centre;
    results = NameAllObjects(
        ObjectNamer(model, WithoutIntrinsics(model, *camera, established), blobs),
        model.objects.size(), seeds, established ? unconfirmed : nullptr);
  }
  // Confident images (an object confirmed by two tile readings, or accepted
  // under the strict rule before the focal length was established) whose
  // focal length the image determines (a minimum inside the bracket) feed
  // the focal length history. At the bracket's end an estimate is only a
  // bound: from the independent renders' first images such bounds (a third
  // of the true focal length) made medians that each later image could only
  // leave by focal_tolerance, and without intrinsics 6% fewer targets were
  // named.
  bool confident = false;
  for (const PoseResult& r : results) {
    confident = confident || (r.count > 0 && (!established || r.tiles >= 2));
  }
  if (confident && interior) history->Add(camera->fx);
  return results;
}

}  // namespace naming
}  // namespace retrotrack
