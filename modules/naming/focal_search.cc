#include "modules/naming/focal_search.h"

#include <algorithm>
#include <cmath>

namespace retrotrack {
namespace naming {

namespace {

// A golden-section minimum within this fraction of the bracket's width from
// an end is taken as lying beyond it.
constexpr double kInteriorFraction = 0.02;
constexpr int kMaxBracketMoves = 8;  // steps of the walk (MinimizeFocal)
constexpr int kEdgeIterations = 8;
// The golden-section search stops at a bracket this narrow in log f, the
// focal length to 1e-4 (after 15 iterations from a bracket of 5% either
// way; 24 narrowed it to 1e-6 and named no target more: 28% fewer cost
// evaluations).
constexpr double kLogFocalTolerance = 1e-4;
// FocalCost's refinement stops at steps this small (PoseRefineOptions::
// step_tolerance, relative to the distance), which a start from the pose
// refined at the previous, nearby focal length reaches in fewer than the
// six steps.
constexpr double kCostStepTolerance = 1e-8;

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
  Prediction scratch;
  for (double f = o.min_focal_widths * camera.width;
       f <= o.max_focal_widths * camera.width; f *= step) {
    camera.fx = camera.fy = f;
    const ObjectNamer namer(model, WithoutIntrinsics(model, camera, false), blobs);
    std::vector<int> per_object(model.objects.size(), 0);
    for (const Seed& seed : seeds) {
      const int obj = model.book.tiles[seed.tile].object;
      for (const Rigid3d& T : namer.SeedPoses(seed)) {
        per_object[obj] = std::max(
            per_object[obj],
            namer.CountAgreeing(model.objects[obj], T,
                                model.options.match.seed_gate_factor * gate, &scratch));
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

// The reprojection error of the matches in results at focal length f, each
// object's pose re-solved from its pose at the previously evaluated focal
// length (at first, the camera's), its distance scaled to keep the image
// scale.
class FocalCost {
 public:
  FocalCost(const NamingModel& model, const ImageBlobs& blobs,
            const std::vector<PoseResult>& results, const Camera& camera)
      : model_(model),
        blobs_(blobs),
        results_(results),
        camera_(camera),
        xn_(blobs.uv.size()),
        start_f_(camera.fx) {
    for (const PoseResult& r : results) start_.push_back(r.T_camera_object);
  }

  double operator()(double f) {
    Camera c = camera_;
    c.fx = c.fy = f;
    double sum = 0;
    for (size_t o = 0; o < results_.size(); ++o) {
      const PoseResult& r = results_[o];
      if (r.count == 0) continue;
      // Only the matched blobs' normalized centres change with f.
      for (int b : r.blob_of_target) {
        if (b >= 0) xn_[b] = c.ImageToNormalized(blobs_.uv[b]);
      }
      Rigid3d T = start_[o];
      T.translation *= f / start_f_;  // keeps the image scale
      if (!RefineMatches(model_.objects[o], r.blob_of_target, xn_, &T,
                         kCostStepTolerance)) {
        Restart();
        return 1e18;
      }
      next_[o] = T;
      int k = 0;
      const double rms =
          MatchResiduals(model_.objects[o], c, T, r.blob_of_target, blobs_.uv, &k);
      sum += rms * rms * k;
    }
    start_.swap(next_);
    start_f_ = f;
    return sum;
  }

 private:
  // After a failed refinement, the next evaluation starts from the named
  // poses again.
  void Restart() {
    start_f_ = camera_.fx;
    for (size_t o = 0; o < results_.size(); ++o)
      start_[o] = results_[o].T_camera_object;
  }

  const NamingModel& model_;
  const ImageBlobs& blobs_;
  const std::vector<PoseResult>& results_;
  const Camera& camera_;
  std::vector<Eigen::Vector2d> xn_;
  std::vector<Rigid3d> start_;  // per object, refined at start_f_
  std::vector<Rigid3d> next_ = std::vector<Rigid3d>(results_.size());
  double start_f_;
};

// Golden-section search of log f in [centre / step, centre * step], to
// kLogFocalTolerance.
// *interior: the minimum lies inside the bracket, not at an end.
double GoldenSection(FocalCost& cost, double centre, double step, bool* interior) {
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  const double lo = std::log(centre / step), hi = std::log(centre * step);
  double a = lo, b = hi;
  double c1 = b - phi * (b - a), c2 = a + phi * (b - a);
  double f1 = cost(std::exp(c1)), f2 = cost(std::exp(c2));
  for (int it = 0; it < 24 && !(b - a < kLogFocalTolerance); ++it) {
    // Still against an end after kEdgeIterations: the minimum lies there or
    // beyond, and the caller walks on.
    if (it == kEdgeIterations && (a == lo || b == hi)) {
      *interior = false;
      return std::exp(a == lo ? lo : hi);
    }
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

// The focal length of least reprojection error near best_f. A minimum at
// the bracket's end lies beyond it (a small object far away trades focal
// length for distance, and its image barely tells them apart): the search
// then walks on in steps while the error falls, a few at most, and brackets
// again.
double MinimizeFocal(FocalCost& cost, double best_f, double step) {
  bool interior = false;
  double f = GoldenSection(cost, best_f, step, &interior);
  if (interior) return f;
  const double dir = f > best_f ? step : 1.0 / step;
  double at = cost(f);
  for (int k = 0; k < kMaxBracketMoves; ++k) {
    const double next = cost(f * dir);
    if (!(next < at)) break;
    f *= dir;
    at = next;
  }
  return GoldenSection(cost, f, step, &interior);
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

namespace {

// One pass from focal length best_f (> 0): names at it, minimizes the
// reprojection error of the matches over f near it, names again at the
// minimum (the camera's focal length then). *confident: the results may
// feed the focal length history.
std::vector<PoseResult> NameFrom(const NamingModel& model, const ImageBlobs& blobs,
                                 const std::vector<Seed>& seeds, double best_f,
                                 double step, bool established, Camera* camera,
                                 std::vector<std::vector<PoseResult>>* unconfirmed,
                                 bool* confident) {
  camera->fx = camera->fy = best_f;
  std::vector<PoseResult> results = NameAllObjects(
      ObjectNamer(model, WithoutIntrinsics(model, *camera, established), blobs),
      model.objects.size(), seeds);
  bool any = false;
  for (const PoseResult& r : results) any = any || r.count > 0;
  if (any) {
    FocalCost cost(model, blobs, results, *camera);
    camera->fx = camera->fy = MinimizeFocal(cost, best_f, step);
    results = NameAllObjects(
        ObjectNamer(model, WithoutIntrinsics(model, *camera, established), blobs),
        model.objects.size(), seeds, established ? unconfirmed : nullptr);
  }
  // Confident images (an object confirmed by two tile readings, or accepted
  // under the strict rule before the focal length was established) feed the
  // focal length history. (Before MinimizeFocal walked on from a bracket's
  // end, such an end was taken as the estimate: from the independent
  // renders' first images, bounds at a third of the true focal length made
  // medians that each later image could only leave by focal_tolerance, and
  // one identifier per camera named 6% fewer targets without intrinsics.)
  *confident = false;
  for (const PoseResult& r : results) {
    *confident = *confident || (r.count > 0 && (!established || r.tiles >= 2));
  }
  return results;
}

}  // namespace

std::vector<PoseResult> NameWithoutIntrinsics(
    const NamingModel& model, const ImageBlobs& blobs, const std::vector<Seed>& seeds,
    Camera* camera, FocalHistory* history,
    std::vector<std::vector<PoseResult>>* unconfirmed) {
  const FocalSearchOptions& o = model.options.focal;
  const bool established = history->Established(o);
  const double step = established ? 1.0 + o.focal_tolerance : 1.2;
  bool confident = false;
  std::vector<PoseResult> results;
  if (established) {
    results = NameFrom(model, blobs, seeds, history->Median(), step, true, camera,
                       unconfirmed, &confident);
  } else {
    // The camera's confident estimates so far, not yet established, start
    // the search (the walk of MinimizeFocal leaves a bracket of 1.2 either
    // way); the grid search, 18 focal lengths with the poses of every seed
    // at each, is left to images that start from no estimate or are
    // confident of nothing from it. (With one identifier per camera, each
    // camera's first three confident images searched the grid: 26 of the
    // 400 images of bench codes --scenes 100, in its 8 identifiers, took a
    // sixth of naming's time without intrinsics; from the estimates, 8
    // searched it, and more targets were named: 98.22% of 500 scenes
    // against 98.10%.)
    if (!history->Empty()) {
      results = NameFrom(model, blobs, seeds, history->Median(), step, false, camera,
                         nullptr, &confident);
    }
    if (!confident) {
      const double best_f = GridSearch(model, blobs, seeds, *camera, step);
      camera->fx = camera->fy = best_f;
      results.clear();
      if (best_f > 0)
        results = NameFrom(model, blobs, seeds, best_f, step, false, camera, nullptr,
                           &confident);
    }
  }
  if (confident) history->Add(camera->fx);
  return results;
}

}  // namespace naming
}  // namespace retrotrack
